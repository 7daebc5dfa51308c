"""FastStair's curriculum terms (mjlab's `CurriculumManager` calls them at every reset)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.managers.manager_base import ManagerTermBase

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv
  from mjlab.managers.curriculum_manager import CurriculumTermCfg


def penalty_scale(mean_age_s: float, episode_s: float, start: float) -> float:
  """The penalty curriculum's factor, from `start` to 1: start + (1 - start) min(1, 2 a / T)
  for a mean age a [s] of the running episodes and an episode length T [s].

  In steady state the running episodes' mean age is E[L^2] / (2 E[L]) for episode lengths L,
  which is E[L] / 2 when they vary little: 2 a / T then estimates the mean episode length as a
  fraction of T, with no state kept across resets or resumes, and a policy that survives whole
  episodes gets the full penalties. With mixed lengths the estimate leans to the long ones
  (half at 1 s and half at 20 s of T = 20 s: 0.96 against a mean of 0.53), so the penalties
  come in as soon as a good share of the robots lives long.
  """
  return start + (1.0 - start) * min(1.0, max(0.0, 2.0 * mean_age_s / episode_s))


class penalty_curriculum(ManagerTermBase):  # noqa: N801 - mjlab names terms as functions
  """Every negative reward weight (Table I's and mjlab's) scaled by `penalty_scale` of the
  envs' mean episode age: 0.1x while the robots fall early, 1x once they live whole episodes
  (holosoma's and UniLab's G1 penalty curriculum, a lever of the walking protocol; positive
  terms keep their weights). The weights are set through mjlab's own curriculum mechanism
  (`RewardManager.get_term_cfg`, as mjlab's ``reward_curriculum`` does), from the weights the
  config was built with, so the factor never compounds."""

  def __init__(self, cfg: CurriculumTermCfg, env: ManagerBasedRlEnv):
    super().__init__(env)
    rm = env.reward_manager
    self._terms = [
      (rm.get_term_cfg(name), rm.get_term_cfg(name).weight)
      for name in rm.active_terms
      if rm.get_term_cfg(name).weight < 0.0
    ]
    self._counter_seen = env.common_step_counter
    self._steps_here = 0  # env steps this process took: the oldest its episodes can be
    self._apply(env, cfg.params.get("start", 0.1))

  def _apply(self, env: ManagerBasedRlEnv, start: float) -> float:
    # rsl_rl's runner starts the episodes at random ages (`init_at_random_ep_len`): an episode
    # is no older than this process's training, so those first ages do not count as survival.
    # The process's steps are not `common_step_counter`, which a resume restores from the
    # checkpoint: two calls (resets) are at most one episode apart, as every env times out,
    # so a larger jump of the counter is that restore, not steps taken here.
    delta = env.common_step_counter - self._counter_seen
    if 0 <= delta <= env.max_episode_length:
      self._steps_here += delta
    self._counter_seen = env.common_step_counter
    age = env.episode_length_buf.clamp(max=self._steps_here)
    age_s = float(age.float().mean()) * env.step_dt
    scale = penalty_scale(age_s, env.max_episode_length_s, start)
    for term_cfg, base in self._terms:
      term_cfg.weight = base * scale
    return scale

  def __call__(
    self, env: ManagerBasedRlEnv, env_ids: torch.Tensor, start: float = 0.1
  ) -> dict[str, torch.Tensor]:
    del env_ids
    return {"penalty_scale": torch.tensor(self._apply(env, start))}
