"""LimX Oli from the shared description: the serial-joint variant builds, weighs what the
robot weighs, stands under PD, and bad paths are named."""

import shutil
from pathlib import Path

import mujoco
import pytest

from faststair.robots.oli import OLI_DESCRIPTION_ENV, OLI_JOINTS, load_oli_spec, resolve_description

SHARED = (
  Path(__file__).resolve().parents[3] / "shared" / "robots" / "limx_oli" / "HU_D04_description"
)
needs_oli = pytest.mark.skipif(
  not SHARED.is_dir(),
  reason=f"LimX Oli description not found at {SHARED} (see ../shared/README.md)",
)


@pytest.fixture(scope="module")
def model():
  return load_oli_spec(SHARED).compile()


@needs_oli
def test_serial_variant_has_the_31_direct_actuators_in_order(model):
  assert model.nu == 31 and len(OLI_JOINTS) == 31
  assert [model.actuator(i).name for i in range(model.nu)] == list(OLI_JOINTS)
  assert model.neq == 0  # the closed-chain constraints are gone
  names = {model.body(i).name for i in range(model.nbody)}
  assert not any("achilles" in n or "waist_A" in n or "waist_B" in n for n in names)


@needs_oli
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


@needs_oli
def test_stands_under_pd_for_a_second_in_plain_mujoco():
  spec = load_oli_spec(SHARED)
  spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
  m = spec.compile()
  d = mujoco.MjData(m)
  mujoco.mj_forward(m, d)
  # Lowest point of the robot's collision geoms (its feet), then set it on the floor.
  robot = [i for i in range(m.ngeom) if m.geom_bodyid[i] > 0 and m.geom_contype[i]]
  half = {mujoco.mjtGeom.mjGEOM_BOX: 2}
  lowest = min(d.geom_xpos[i][2] - m.geom_size[i][half.get(m.geom_type[i], 0)] for i in robot)
  d.qpos[2] -= lowest - 0.002
  start = d.qpos[:3].copy()
  while d.time < 1.0:
    mujoco.mj_step(m, d)
  assert abs(d.qpos[2] - start[2]) < 0.03 and abs(d.qpos[0] - start[0]) < 0.05


def test_missing_and_damaged_descriptions_are_named(tmp_path, monkeypatch):
  monkeypatch.delenv(OLI_DESCRIPTION_ENV, raising=False)
  with pytest.raises(FileNotFoundError, match="no LimX Oli description given"):
    resolve_description()
  with pytest.raises(FileNotFoundError, match=f"{tmp_path}.*is incomplete.*xml/HU_D04_01.xml"):
    resolve_description(tmp_path)


@needs_oli
def test_damaged_xml_is_named(tmp_path, monkeypatch):
  copy = tmp_path / "HU_D04_description"
  shutil.copytree(SHARED / "urdf", copy / "urdf")
  (copy / "meshes" / "HU_D04_01").mkdir(parents=True)
  (copy / "xml").mkdir()
  (copy / "xml" / "HU_D04_01.xml").write_text("<mujoco><worldbody><body></mujoco>")
  with pytest.raises(ValueError, match="does not parse"):
    load_oli_spec(copy)
  monkeypatch.setenv(OLI_DESCRIPTION_ENV, str(SHARED))
  assert resolve_description() == SHARED
