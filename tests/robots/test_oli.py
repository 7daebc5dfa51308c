"""LimX Oli from the shared description, in plain MuJoCo: the serial-joint variant builds,
weighs what the robot weighs, stands under PD, its mjlab entity spec has what the task reads,
and bad paths are named. Tests that need the description skip when it is absent."""

import shutil

import mujoco
import numpy as np
import pytest

from faststair.robots.oli import (
  OLI_DESCRIPTION_ENV,
  OLI_JOINTS,
  OLI_STANCE,
  load_oli_spec,
  oli_entity_spec,
  resolve_description,
)
from faststair.robots.stance import joint_qpos


@pytest.fixture(scope="module")
def model(oli_description):
  return load_oli_spec(oli_description).compile()


@pytest.fixture(scope="module")
def entity_model(oli_description):
  return oli_entity_spec(oli_description).compile()


def test_serial_variant_has_the_31_direct_actuators_in_order(model):
  assert model.nu == 31 and len(OLI_JOINTS) == 31
  assert [model.actuator(i).name for i in range(model.nu)] == list(OLI_JOINTS)
  assert model.neq == 0  # the closed-chain constraints are gone
  names = {model.body(i).name for i in range(model.nbody)}
  assert not any("achilles" in n or "waist_A" in n or "waist_B" in n for n in names)


def test_mass_armature_and_gains(model):
  assert model.body_subtreemass[1] == pytest.approx(54.05, abs=0.05)  # the paper: ~55 kg
  hip = model.joint("left_hip_pitch_joint").dofadr[0]
  ankle = model.joint("left_ankle_roll_joint").dofadr[0]
  # SRDF: rotor inertia x gear^2 = 0.000226 x 25^2 = 0.14125; 0.0001424 x 36^2 = 0.1845504.
  assert model.dof_armature[hip] == pytest.approx(0.14125)
  assert model.dof_armature[ankle] == pytest.approx(0.1845504)
  # kp = armature (2 pi 10)^2 = 0.14125 x 3947.84 = 557.63; effort 140 N m from the URDF.
  act = model.actuator("left_hip_pitch_joint").id
  assert model.actuator_gainprm[act, 0] == pytest.approx(557.63, abs=0.01)
  assert tuple(model.actuator_forcerange[act]) == (-140.0, 140.0)


@pytest.mark.parametrize("pose", ["zero", "default"])
def test_stands_under_pd_for_a_second_in_plain_mujoco(oli_description, pose):
  spec = load_oli_spec(oli_description)
  spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
  m = spec.compile()
  d = mujoco.MjData(m)
  if pose == "default":
    d.qpos[:] = joint_qpos(m, OLI_STANCE)
  # Position actuators hold the joints at the pose they start in.
  d.ctrl[:] = [d.qpos[m.jnt_qposadr[m.actuator_trnid[a, 0]]] for a in range(m.nu)]
  mujoco.mj_forward(m, d)
  # Lowest point of the robot's collision geoms (its feet), then set it on the floor.
  robot = [i for i in range(m.ngeom) if m.geom_bodyid[i] > 0 and m.geom_contype[i]]
  half = {mujoco.mjtGeom.mjGEOM_BOX: 2}
  lowest = min(d.geom_xpos[i][2] - m.geom_size[i][half.get(m.geom_type[i], 0)] for i in robot)
  d.qpos[2] -= lowest - 0.002
  start = d.qpos[:3].copy()
  while d.time < 1.0:
    mujoco.mj_step(m, d)
  assert abs(d.qpos[2] - start[2]) < 0.06 and abs(d.qpos[0] - start[0]) < 0.05
  assert d.qpos[3] > 0.999  # upright: the base quaternion stays near identity


def test_missing_and_damaged_descriptions_are_named(tmp_path, monkeypatch):
  monkeypatch.delenv(OLI_DESCRIPTION_ENV, raising=False)
  with pytest.raises(FileNotFoundError, match="no LimX Oli description given"):
    resolve_description()
  with pytest.raises(FileNotFoundError, match=f"{tmp_path}.*is incomplete.*xml/HU_D04_01.xml"):
    resolve_description(tmp_path)


def test_damaged_xml_is_named(tmp_path, monkeypatch, oli_description):
  copy = tmp_path / "HU_D04_description"
  shutil.copytree(oli_description / "urdf", copy / "urdf")
  (copy / "meshes" / "HU_D04_01").mkdir(parents=True)
  (copy / "xml").mkdir()
  (copy / "xml" / "HU_D04_01.xml").write_text("<mujoco><worldbody><body></mujoco>")
  with pytest.raises(ValueError, match="does not parse"):
    load_oli_spec(copy)
  monkeypatch.setenv(OLI_DESCRIPTION_ENV, str(oli_description))
  assert resolve_description() == oli_description
  # The parent directory (limx_oli/) is accepted too, and relative paths come back absolute
  # (checkpoints record them).
  assert resolve_description(oli_description.parent) == oli_description
  monkeypatch.chdir(oli_description.parent.parent)
  assert resolve_description("limx_oli") == oli_description


def test_entity_spec_has_what_the_mjlab_task_reads(entity_model):
  m = entity_model
  assert m.nu == 0  # the entity config adds the actuators
  names = {m.geom(i).name for i in range(m.ngeom)}
  assert "floor" not in names and {"left_sole_collision", "right_sole_collision"} <= names
  hits = [i for i in range(m.ngeom) if m.geom_contype[i] or m.geom_conaffinity[i]]
  assert all(m.geom(i).name.split("_collision")[0] for i in hits)
  assert all("_collision" in m.geom(i).name for i in hits)
  assert not any(m.geom_type[i] == mujoco.mjtGeom.mjGEOM_MESH for i in hits)  # hands: boxes
  # mjlab's groups: collisions 3, visuals 2; group 0 (terrain, what rays see) has none.
  assert {int(m.geom_group[i]) for i in hits} == {3}
  assert {int(m.geom_group[i]) for i in range(m.ngeom) if i not in hits} == {2}
  assert {m.sensor(i).name for i in range(m.nsensor)} == {
    "imu_ang_vel",
    "imu_lin_vel",
    "root_angmom",
  }
  assert m.body_subtreemass[1] == pytest.approx(54.05, abs=0.05)
  # Sole sites at the sole boxes' bottom centre.
  d = mujoco.MjData(m)
  mujoco.mj_forward(m, d)
  for side in ("left", "right"):
    site = d.site(f"{side}_foot").xpos
    box = m.geom(f"{side}_sole_collision")
    bottom = d.geom_xpos[box.id] - d.geom_xmat[box.id].reshape(3, 3)[:, 2] * m.geom_size[box.id][2]
    np.testing.assert_allclose(site, bottom, atol=1e-9)


def test_default_pose_has_level_forward_soles(entity_model):
  m = entity_model
  d = mujoco.MjData(m)
  d.qpos[:] = joint_qpos(m, OLI_STANCE)
  mujoco.mj_kinematics(m, d)
  for side in ("left", "right"):
    rot = d.xmat[m.body(f"{side}_ankle_roll_link").id].reshape(3, 3)
    np.testing.assert_allclose(rot, np.eye(3), atol=1e-3)
  assert d.qpos[m.joint("left_knee_joint").qposadr[0]] == 0.5
  # Mirror symmetry of the pose: the soles' sites mirror across the sagittal plane.
  left, right = d.site("left_foot").xpos, d.site("right_foot").xpos
  np.testing.assert_allclose(left * [1, -1, 1], right, atol=1e-6)


def test_hands_are_their_meshes_bounding_boxes_at_the_first_compile(model, oli_description):
  """Each hand's collision mesh becomes its bounding box, and the first compile of the entity
  spec (mjlab's) gives that box, as every later compile does (MuJoCo would otherwise fit the
  box to the mesh's inertia once more)."""
  spec = oli_entity_spec(oli_description)
  first = spec.compile()
  again = spec.compile()
  for side in ("left", "right"):
    body = model.body(f"{side}_wrist_roll_link").id
    (mesh,) = [
      g
      for g in range(model.ngeom)
      if model.geom_bodyid[g] == body
      and model.geom_contype[g]
      and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
    ]
    box = first.geom(f"{side}_wrist_roll_link_collision").id
    assert first.geom_type[box] == mujoco.mjtGeom.mjGEOM_BOX
    np.testing.assert_allclose(first.geom_size[box], model.geom_aabb[mesh, 3:], rtol=1e-6)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[mesh])
    centre = model.geom_pos[mesh] + rot.reshape(3, 3) @ model.geom_aabb[mesh, :3]
    np.testing.assert_allclose(first.geom_pos[box], centre, atol=1e-9)
    for field in ("geom_size", "geom_pos", "geom_quat"):
      np.testing.assert_array_equal(getattr(first, field)[box], getattr(again, field)[box])
