"""A humanoid as FastStair sees it: the mjlab entity plus the names and sizes the task needs.

Another humanoid drops in as one more factory returning a `RobotSpec` (registered in
`faststair.robots.registry`); the task, planner and CLI read only these fields.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import tyro

from faststair.utils.errors import FastStairInputError

if TYPE_CHECKING:
  # mjlab and the planner (torch) are imported by the factories: every command's options
  # (RobotDescription) come from here, and `faststair ... --help` must not wait for torch.
  from mjlab.entity import EntityCfg
  from mjlab.envs import ManagerBasedRlEnvCfg
  from mjlab.sim import MujocoCfg

  from faststair.planner import PlannerCfg


@dataclass(kw_only=True, frozen=True)
class RobotSpec:
  """Robot-specific names and constants of the stair task."""

  name: str
  """Short name used in task ids and on the command line (``--robot g1``)."""
  entity_cfg: Callable[[], EntityCfg]
  """Factory of the mjlab entity (articulation, actuators, initial state)."""
  velocity_env_cfg: Callable[[bool], ManagerBasedRlEnvCfg]
  """The robot's mjlab rough-terrain velocity task, ``(play) -> cfg``: FastStair's baseline
  (its rewards, actions, sensors and events) and the reference of `faststair bench env`."""
  velocity_task_id: str
  """mjlab's registered id of that task."""
  base_body: str
  """Body the elevation map and base height hang from (the pelvis)."""
  torso_body: str
  """Body whose orientation the upright terms read."""
  foot_sites: tuple[str, str]
  """(left, right) sole sites: foot positions for the planner and the foothold reward."""
  foot_geoms: tuple[str, ...]
  """Sole collision geoms (friction randomisation)."""
  planner: PlannerCfg
  """Planner parameters derived from this robot's geometry (z0, step width, foot size)."""
  base_height: float
  """Nominal base height over the stance sole [m] (base-height reward target)."""
  randomized_bodies: tuple[str, ...]
  """Bodies (regexes) whose mass and inertia are randomised: base, waist, legs."""
  swing_clearance: float = 0.08
  """Swing apex clearance over the higher of lift-off and landing [m]."""
  control_dt: float = 0.02
  """Policy period [s] (the stair task's decimation is control_dt / physics dt). The G1 keeps
  mjlab's 50 Hz; Oli runs at the paper's 100 Hz. Recorded in the checkpoint and the ONNX
  metadata; sim2sim runs the policy at it."""
  head_camera: tuple[str, tuple[float, float, float], float] = (
    "torso_link",
    (0.08, 0.0, 0.43),
    50.0,
  )
  """Depth camera mount: (body, position in the body frame [m], pitch below the body's
  horizon [deg]). The G1's default: on the front of the head (head sphere at z = 0.43 m),
  looking 50 deg down so the D435i's 58 deg vertical field covers ~0.3-2 m ahead."""
  joint_velocity_limits: Mapping[str, float] | None = None
  """Joint -> velocity limit [rad/s] where the description gives one (Oli: its URDF). MuJoCo's
  position actuators cannot enforce it; it travels to deployment in the export's metadata."""
  description: Path | None = None
  """The robot description this spec was built from, for robots read from a path
  (``--robot-description``); None for robots shipped with mjlab."""
  second_simulator: Callable[[], RobotSpec] | None = None
  """The same robot with its richer source contact model, which ``sim2sim --engine mjlab``
  runs a policy on (the G1: mjlab's seven capsules per sole, where the task steps two); None:
  this spec itself."""

  def mujoco_options(self) -> MujocoCfg:
    """The MuJoCo solver options (timestep, integrator, cone, iterations, ...) of the robot's
    velocity task, which the stair task keeps: what plain MuJoCo (sim2sim) must apply."""
    return self.velocity_env_cfg(True).sim.mujoco


def control_decimation(control_dt: float, physics_dt: float) -> int:
  """Physics steps per policy step; a control period that is no whole number of physics
  steps is an error naming both."""
  n = round(control_dt / physics_dt)
  if n < 1 or abs(n * physics_dt - control_dt) > 1e-9:
    # Its non-constant callers pass a policy's recorded rate (policy contract, ONNX metadata) and a
    # robot description's timestep: input, not a bug.
    raise FastStairInputError(
      f"control_dt {control_dt} s is not a whole number of physics steps of {physics_dt} s"
    )
  return n


RobotDescription = Annotated[
  Path | None,
  tyro.conf.arg(
    help="Robot description directory, for robots read from a path (oli: HU_D04_description; "
    "default $FASTSTAIR_OLI_DESCRIPTION, or the path recorded with the checkpoint)."
  ),
]
"""The ``--robot-description`` option of every command that builds a robot."""
