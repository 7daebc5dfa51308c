"""Registers FastStair's tasks with mjlab, so mjlab's own ``train``/``play``/``list_envs`` see
them: ``FastStair-<Stage>-<Robot>`` and a ``-Play`` variant (no observation noise, pushes or
curriculum), each with its PPO config and `FastStairRunner`. It sits in the rl layer, above the
task configs and the runner it pairs (as mjlab's ``tasks/velocity/config/g1/__init__.py``
pairs its env and rl configs); nothing in FastStair imports it.

mjlab loads this module through its ``mjlab.tasks`` entry point whenever mjlab is first
imported. When that first import happens inside a FastStair module that is still being
imported (``import faststair.rl.runner`` runs ``import mjlab`` at its top), registering now
would read that half-initialised module: mjlab's design makes every first ``import mjlab``
re-enter its task packages, whatever their import graph. The registration is then skipped
(FastStair's own commands build their configs directly) and `register_all` can be called
later by whoever wants mjlab's registry in such a process.
"""

from __future__ import annotations

import sys


def task_id(stage: str, robot: str, play: bool = False) -> str:
  """``FastStair-Pretrain-G1``, ``FastStair-ExpertLow-G1-Play``, ..."""
  name = "".join(part.capitalize() for part in stage.split("-"))
  return f"FastStair-{name}-{robot.upper()}" + ("-Play" if play else "")


def register_all() -> None:
  """Register every stage for every robot (idempotent). Robots read from a path (Oli) are
  registered when their description is found ($FASTSTAIR_OLI_DESCRIPTION), with their
  velocity task (mjlab's G1 PPO settings) when mjlab has none."""
  from mjlab.tasks.registry import list_tasks, register_mjlab_task
  from mjlab.tasks.velocity.config.g1.rl_cfg import unitree_g1_ppo_runner_cfg
  from mjlab.tasks.velocity.rl import VelocityOnPolicyRunner

  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.rl.runner import FastStairRunner
  from faststair.robots.registry import ROBOTS
  from faststair.tasks.stages import STAGE_SPECS
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg
  from faststair.tasks.walk_levers import WalkLevers

  known = set(list_tasks())
  for robot_name, make_robot in ROBOTS.items():
    try:
      robot = make_robot()
    except FileNotFoundError:
      continue  # no description on this machine
    if robot.velocity_task_id not in known:
      rl = unitree_g1_ppo_runner_cfg()
      rl.experiment_name = f"{robot_name}_velocity"
      train, play = robot.velocity_env_cfg(False), robot.velocity_env_cfg(True)
      register_mjlab_task(robot.velocity_task_id, train, play, rl, VelocityOnPolicyRunner)
    for spec in STAGE_SPECS.values():
      if task_id(spec.name, robot_name) in known:
        continue
      # The recipe's walk levers, as `faststair train` adds them (the play task needs no
      # rewards or curricula).
      train = WalkLevers().apply(stairs_env_cfg(robot, spec))
      play = stairs_env_cfg(robot, spec, play=True)
      rl = stairs_ppo_cfg(spec, robot_name, robot.control_dt)
      register_mjlab_task(task_id(spec.name, robot_name), train, play, rl, FastStairRunner)
      play_id = task_id(spec.name, robot_name, play=True)
      register_mjlab_task(play_id, play, play, rl, FastStairRunner)


def _faststair_mid_import() -> bool:
  return any(
    getattr(getattr(module, "__spec__", None), "_initializing", False)
    for name, module in list(sys.modules.items())
    if name.startswith("faststair") and name != __name__
  )


if not _faststair_mid_import():
  register_all()
