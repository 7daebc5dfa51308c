"""A twist command written by a script instead of drawn at random: sim-to-sim's command.

`ScriptedTwistCommand` is mjlab's `UniformVelocityCommand` (the ``twist`` term every tracking
reward, observation and the foothold planner read) whose command is, at every update, what its
`profile` returns for the env's current state: the stairs15 run's speed ramp as a function of
time, the tower's circle follower as a function of the base pose. It runs where mjlab runs a
command term, after the step's physics, resets and ``forward()`` and before the observations,
so the policy sees the command of the step it acts in; on both reset paths too, where mjlab
computes the commands after the reset's ``forward()``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
from mjlab.tasks.velocity.mdp.velocity_command import (
  UniformVelocityCommand,
  UniformVelocityCommandCfg,
)

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv

TwistProfile = Callable[["ManagerBasedRlEnv"], torch.Tensor]
"""env -> the twist (v_x, v_y, w_z) to command now, ``[num_envs, 3]`` (base yaw frame)."""


class ScriptedTwistCommand(UniformVelocityCommand):
  """mjlab's velocity command, set by `cfg.profile` instead of drawn from its ranges; no
  standing, heading-controlled or world-frame envs."""

  cfg: ScriptedTwistCommandCfg

  def _resample_command(self, env_ids: torch.Tensor) -> None:
    # Nothing to draw. A reset resamples inside `_reset_idx`, before `forward()`, on stale
    # derived state; the command manager's compute right after the forward updates it (both
    # reset paths), so the profile only ever sees fresh state.
    del env_ids

  def _update_command(self, env_ids: torch.Tensor | None = None) -> None:
    del env_ids
    twist = self.cfg.profile(self._env)
    if twist.shape != self.vel_command_b.shape:
      raise ValueError(
        f"the twist profile returned {tuple(twist.shape)}, the command is "
        f"{tuple(self.vel_command_b.shape)}"
      )
    self.vel_command_b[:] = twist.to(self.vel_command_b)


@dataclass(kw_only=True)
class ScriptedTwistCommandCfg(UniformVelocityCommandCfg):
  profile: TwistProfile
  """The command as a function of the env (its episode time, the robot's state)."""
  heading_command: bool = False
  rel_heading_envs: float = 0.0

  def build(self, env: ManagerBasedRlEnv) -> ScriptedTwistCommand:
    return ScriptedTwistCommand(self, env)
