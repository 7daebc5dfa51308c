"""The camera tools' plain-MuJoCo scene (`faststair.sim2sim.raycast.scene_model`) applies
`RobotSpec.mujoco_options()`: they must be the stair task's own, for every stage, training and
play (the task changes none of them today; this holds it so)."""

from __future__ import annotations

import pytest

from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN, STAGE_SPECS
from faststair.tasks.stairs_env_cfg import stairs_env_cfg


@pytest.mark.parametrize("play", [False, True])
def test_the_stair_task_keeps_the_robots_solver_options(play):
  robot = robot_spec("g1")
  options = robot.mujoco_options()
  assert options.timestep == pytest.approx(0.005)
  for spec in STAGE_SPECS.values():
    assert stairs_env_cfg(robot, spec, play=play).sim.mujoco == options, spec.name


def test_olis_too(oli_description):
  robot = robot_spec("oli", oli_description)
  assert stairs_env_cfg(robot, PRETRAIN).sim.mujoco == robot.mujoco_options()
