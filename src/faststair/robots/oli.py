"""LimX Oli (HU_D04_01) from LimX's public description, read from a path, never copied.

`load_oli_spec(path)` builds the RL-ready serial-joint variant in memory with MjSpec:

- repairs the MJCF's comma-separated quaternions (``left/right_hand_manip``), which MuJoCo
  rejects, and points the mesh directory at the description;
- removes the closed-chain linkages that drive the ankles and the waist (the A/B achilles
  cranks and rods, the waist A/B cranks and rods, their 6 equality constraints and the motors
  on the crank joints), keeping their mass on the parent bodies: LimX's walking controller
  acts on the direct joints, and so does ours;
- puts a position actuator on each of the 31 direct joints (`OLI_JOINTS`, in that order), with
  the rotor inertia reflected through the gear as armature (SRDF: rotor inertia x ratio^2),
  effort limits from the URDF, and PD gains from the rule mjlab uses for the G1:
  kp = armature (2 pi 10 Hz)^2, kd = 2 x 2.0 x armature (2 pi 10 Hz) (`actuator_params`; the
  URDF's velocity limits are read too, but MuJoCo's position actuators cannot enforce them).

`oli_entity_spec(path)` is the same robot prepared as an mjlab entity (no actuators: mjlab's
config adds them, see `faststair.robots.oli_mjlab`).

Approximation: a crank-rod linkage maps motor torque to joint torque through a
configuration-dependent Jacobian; the serial variant treats that map as identity and uses
the URDF's joint-space effort limits (42 N m at the ankle and waist joints).
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from faststair.utils.errors import FastStairInputError, InputFileNotFound

OLI_DESCRIPTION_ENV = "FASTSTAIR_OLI_DESCRIPTION"
"""Environment variable with the path of ``HU_D04_description`` (or `--robot-description`)."""

_LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
_ARM = (
  "shoulder_pitch",
  "shoulder_roll",
  "shoulder_yaw",
  "elbow",
  "wrist_yaw",
  "wrist_pitch",
  "wrist_roll",
)
OLI_JOINTS: tuple[str, ...] = (
  *(f"{side}_{j}_joint" for side in ("left", "right") for j in _LEG),
  "waist_yaw_joint",
  "waist_roll_joint",
  "waist_pitch_joint",
  "head_yaw_joint",
  "head_pitch_joint",
  *(f"{side}_{j}_joint" for side in ("left", "right") for j in _ARM),
)
"""The 31 actuated joints, in actuator order: legs (6 + 6), waist (3), head (2), arms (7 + 7)."""

LINKAGE_BODIES = (
  "left_A_achilles_link",
  "left_B_achilles_link",
  "right_A_achilles_link",
  "right_B_achilles_link",
  "waist_A_link",
  "waist_B_link",
)
"""Roots of the closed-chain linkages (their rods are children) removed in the serial variant."""

NATURAL_FREQ = 2 * math.pi * 10.0
DAMPING_RATIO = 2.0
"""PD rule of mjlab's G1 constants, applied to Oli's reflected rotor inertias."""


def resolve_description(path: str | os.PathLike | None = None) -> Path:
  """The description directory from `path` or $FASTSTAIR_OLI_DESCRIPTION, checked."""
  raw = path if path is not None else (os.environ.get(OLI_DESCRIPTION_ENV) or None)
  if raw is None:
    raise InputFileNotFound(
      f"no LimX Oli description given: pass --robot-description PATH or set {OLI_DESCRIPTION_ENV} "
      "to the HU_D04_description directory"
    )
  root = Path(raw).expanduser().resolve()  # recorded with checkpoints: absolute
  if root.name != "HU_D04_description" and (root / "HU_D04_description").is_dir():
    root = root / "HU_D04_description"
  for rel in (
    "xml/HU_D04_01.xml",
    "urdf/HU_D04_01.urdf",
    "urdf/HU_D04_01.srdf",
    "meshes/HU_D04_01",
  ):
    if not (root / rel).exists():
      raise InputFileNotFound(
        f"LimX Oli description at {root} is incomplete: {root / rel} is missing"
      )
  return root


def _xml_root(path: Path) -> ET.Element:
  """The root element of a description's XML file; a malformed one is an input error."""
  try:
    return ET.parse(path).getroot()
  except ET.ParseError as e:
    raise FastStairInputError(f"{path} is not well-formed XML ({e})") from None


def joint_limits(urdf: Path) -> dict[str, tuple[float, float]]:  # (effort, velocity)
  """Joint -> (effort [N m], velocity [rad/s]) from the URDF's <limit> tags."""
  out = {}
  for joint in _xml_root(urdf).iter("joint"):
    limit = joint.find("limit")
    if limit is not None and "effort" in limit.attrib:
      out[joint.attrib["name"]] = (float(limit.attrib["effort"]), float(limit.attrib["velocity"]))
  return out


def reflected_inertia(srdf: Path) -> dict[str, float]:
  """Joint -> armature [kg m^2] = rotor inertia x gear ratio^2 (the SRDF's rotor_params)."""
  out = {}
  for joint in _xml_root(srdf).iter("joint"):
    if "gear_ratio" in joint.attrib:
      out[joint.attrib["name"]] = (
        float(joint.attrib["mass"]) * float(joint.attrib["gear_ratio"]) ** 2
      )
  return out


OLI_STANCE: dict[str, float] = {
  ".*_hip_pitch_joint": -0.25,
  ".*_knee_joint": 0.5,
  ".*_ankle_pitch_joint": -0.2739,
  "left_hip_yaw_joint": -0.1075,
  "right_hip_yaw_joint": 0.1075,
  "left_ankle_roll_joint": -0.0122,
  "right_ankle_roll_joint": 0.0122,
  "left_shoulder_roll_joint": 0.15,
  "right_shoulder_roll_joint": -0.15,
  ".*_elbow_joint": -0.3,
}
"""Default (knees-bent) pose: hip pitch -0.25 rad and knee 0.5 rad, the rest solved so each sole
lies flat and points forward. Oli's hip pitch axes are tilted 25 deg out of the sagittal plane
((0, 0.906, -/+0.423) in the pelvis), so hip flexion alone would yaw the foot by 0.25 x 0.423 rad;
hip yaw and ankle pitch/roll undo it (least squares on the sole's orientation, residual
< 1e-10; `tests/robots/test_oli.py` checks the soles are level). Elbows 0.3 rad forward and
shoulders 0.15 rad out keep the arms clear of the torso."""

VISUAL_GROUP, COLLISION_GROUP = 2, 3
"""Geom groups of the mjlab entity, as in mjlab's G1 (terrain is group 0)."""
LEFT_SOLE, RIGHT_SOLE = "left_sole_collision", "right_sole_collision"
"""The sole boxes (``left_foot``/``right_foot`` in the MJCF, 0.26 m x 0.094 m), renamed so
mjlab's collision configs can select every collision geom by the ``_collision`` suffix."""
FOOT_SITE_POS = (0.018, 0.0, -0.0635)
"""Sole sites ``left_foot``/``right_foot`` in the ankle roll link: the sole box's bottom centre
(box at (0.018, 0, -0.0535), half height 0.01 m), where the planner's foothold is measured."""


def _serial_spec(path: str | os.PathLike | None) -> mujoco.MjSpec:
  """The repaired description with the linkages removed and armature set, without actuators."""
  root = resolve_description(path)
  xml = (root / "xml/HU_D04_01.xml").read_text()
  # MuJoCo wants space-separated numbers; two quats in the release use commas.
  xml = re.sub(
    r'quat="([^"]*)"',
    lambda m: 'quat="' + " ".join(m.group(1).replace(",", " ").split()) + '"',
    xml,
  )
  try:
    spec = mujoco.MjSpec.from_string(xml)
  except ValueError as e:
    raise FastStairInputError(f"LimX Oli description at {root} does not parse: {e}") from e
  spec.meshdir = str((root / "meshes/HU_D04_01").resolve())
  # The linkages' mass stays on the robot: each one's subtree mass goes to its parent body
  # (as a point mass at the parent's CoM: the rods are light and close to it).
  full = spec.compile()
  for name in LINKAGE_BODIES:
    body = full.body(name)
    parent = spec.body(full.body(int(full.body_parentid[body.id])).name)
    parent.mass = parent.mass + float(full.body_subtreemass[body.id])
    spec.delete(spec.body(name))
  for element in (*spec.equalities, *spec.actuators):
    spec.delete(element)
  kept = {j.name for j in spec.joints}
  for sensor in list(spec.sensors):
    if sensor.objtype == mujoco.mjtObj.mjOBJ_JOINT and sensor.objname not in kept:
      spec.delete(sensor)
  missing = [j for j in OLI_JOINTS if j not in kept]
  if missing:
    raise FastStairInputError(f"LimX Oli description at {root} lacks the joints {missing}")
  armature = reflected_inertia(root / "urdf/HU_D04_01.srdf")
  for name in OLI_JOINTS:
    spec.joint(name).armature = armature[name]
  return spec


def actuator_params(path: str | os.PathLike | None = None) -> dict[str, tuple[float, ...]]:
  """Joint -> (armature [kg m^2], kp [N m/rad], kd [N m s/rad], effort [N m], velocity
  [rad/s]), in `OLI_JOINTS` order: the SRDF's reflected inertia, mjlab's G1 PD rule on it,
  the URDF's limits."""
  root = resolve_description(path)
  limits = joint_limits(root / "urdf/HU_D04_01.urdf")
  armature = reflected_inertia(root / "urdf/HU_D04_01.srdf")
  out = {}
  for name in OLI_JOINTS:
    if name not in armature or name not in limits:
      raise FastStairInputError(f"LimX Oli description at {root}: no rotor/limit data for {name}")
    a = armature[name]
    out[name] = (a, a * NATURAL_FREQ**2, 2 * DAMPING_RATIO * a * NATURAL_FREQ, *limits[name])
  return out


def load_oli_spec(path: str | os.PathLike | None = None) -> mujoco.MjSpec:
  """The serial-joint Oli for plain MuJoCo, with its 31 position actuators (see the module)."""
  spec = _serial_spec(path)
  for name, (_arm, kp, kd, effort, _vel) in actuator_params(path).items():
    act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=kp, kv=kd)
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-effort, effort]
  return spec


def oli_entity_spec(path: str | os.PathLike | None = None, visual: bool = True) -> mujoco.MjSpec:
  """The serial-joint Oli as an mjlab entity: actuators come from the entity config.

  Besides `_serial_spec`: the MJCF's own floor, light, camera and textures go (the scene
  brings its own); every collision geom is named ``<body>_collision[<i>]`` (the soles
  `LEFT_SOLE`/`RIGHT_SOLE`); the hands' mesh collision geoms become their bounding boxes (a
  mesh-vs-terrain convex test per hand per step buys nothing on stairs); the sole sites, the
  ``imu_ang_vel``/``imu_lin_vel`` sensors (at the pelvis IMU site) and the ``root_angmom``
  sensor mjlab's velocity task reads are added. ``visual=False`` also drops the 32 visual
  meshes (faster compile, nothing to look at)."""
  spec = _serial_spec(path)
  # The simulation config sets the step and sizes the contact buffers; MuJoCo's defaults here
  # keep mjlab's scene from warning about the MJCF's 1 ms step and 1000-contact buffers.
  spec.njmax = spec.nconmax = -1
  spec.option.timestep = mujoco.MjOption().timestep
  for element in (
    *spec.worldbody.geoms,
    *spec.worldbody.lights,
    *spec.worldbody.cameras,
    *spec.textures,
    *spec.materials,
    *spec.sensors,
  ):
    spec.delete(element)
  # mjlab's geom groups: terrain 0 (what the map's rays and the camera see), visual 2,
  # collision 3. The MJCF puts collisions in group 0, where the robot would see itself.
  soles = {"left_foot": LEFT_SOLE, "right_foot": RIGHT_SOLE}
  for body in spec.bodies[1:]:
    hits = [g for g in body.geoms if g.contype or g.conaffinity]
    for i, geom in enumerate(hits):
      geom.name = soles.get(geom.name) or f"{body.name}_collision" + (
        str(i) if len(hits) > 1 else ""
      )
      geom.group = COLLISION_GROUP
    for geom in body.geoms:
      if not (geom.contype or geom.conaffinity):
        geom.group = VISUAL_GROUP
  model = spec.compile()
  for side in ("left", "right"):
    geom = spec.geom(f"{side}_wrist_roll_link_collision")
    g = model.geom(geom.name).id
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[g])
    geom.type = mujoco.mjtGeom.mjGEOM_BOX
    geom.meshname = ""
    geom.pos = model.geom_pos[g] + rot.reshape(3, 3) @ model.geom_aabb[g, :3]
    geom.quat = model.geom_quat[g]
    geom.size = model.geom_aabb[g, 3:]
    spec.body(f"{side}_ankle_roll_link").add_site(name=f"{side}_foot", pos=FOOT_SITE_POS)
  spec.add_sensor(
    name="imu_ang_vel", type=mujoco.mjtSensor.mjSENS_GYRO, objtype=mujoco.mjtObj.mjOBJ_SITE,
    objname="imu",
  )  # fmt: skip
  spec.add_sensor(
    name="imu_lin_vel", type=mujoco.mjtSensor.mjSENS_VELOCIMETER,
    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu",
  )  # fmt: skip
  spec.add_sensor(
    name="root_angmom", type=mujoco.mjtSensor.mjSENS_SUBTREEANGMOM,
    objtype=mujoco.mjtObj.mjOBJ_BODY, objname="base_link",
  )  # fmt: skip
  if not visual:
    for geom in [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH]:
      spec.delete(geom)
    for mesh in list(spec.meshes):
      spec.delete(mesh)
  # MuJoCo (3.11) still fits a geom to the mesh it held at the previous compile: the next
  # compile after the change above makes each hand the mesh's equivalent-inertia box (half
  # sizes 0.022 x 0.034 x 0.101 m, 8 cm off), not the bounding box set there; later ones give
  # the spec's box. This compile settles the spec, so every compile of it (mjlab's, the MuJoCo
  # C engine's) gives the bounding box (tests/robots/test_oli.py). Before this, mjlab's Oli
  # model had the inertia boxes (no Oli policy had been trained on it).
  spec.compile()
  return spec
