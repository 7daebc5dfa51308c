"""FastStair's PPO: rsl_rl's, with the one update a compact resume needs (`refill_moments`).
Every FastStair runner config names it (`faststair.rl.ppo_cfg.stairs_ppo_cfg`)."""

from __future__ import annotations

from rsl_rl.algorithms import PPO


class FastStairPPO(PPO):
  """rsl_rl's PPO plus `refill_moments`: after a resume without Adam's moments (the compact
  checkpoint form), restore the adapted learning rate and run the next update at lr 0, so
  its minibatch steps fill the moments from real gradients without moving the policy
  (`faststair.rl.runner.FastStairRunner._reestimate_moments` gives the measurements)."""

  def __init__(self, *args, **kwargs) -> None:
    super().__init__(*args, **kwargs)
    self._moments_only = False

  def refill_moments(self, learning_rate: float) -> None:
    """Restore `learning_rate` (the adaptive schedule's value the checkpoint recorded) and
    make the next `update` a moments-only one."""
    self.learning_rate = float(learning_rate)
    self._moments_only = True

  def update(self) -> dict:
    if not self._moments_only:
      return super().update()
    self._moments_only = False
    lr, desired_kl = self.learning_rate, self.desired_kl
    for group in self.optimizer.param_groups:
      group["lr"] = 0.0
    # The adaptive schedule would lift lr 0 to its 1e-5 floor on a KL above 2x the target
    # (the rollout's normaliser updates alone can cause one): off for this update.
    self.learning_rate, self.desired_kl = 0.0, None
    try:
      return super().update()
    finally:
      self.learning_rate, self.desired_kl = lr, desired_kl
      for group in self.optimizer.param_groups:
        group["lr"] = lr
