"""FastStair's PPO: rsl_rl's, with the one update a compact resume needs (`refill_moments`) and
an optional bf16 update (`update_precision`). Every FastStair runner config names it
(`faststair.rl.ppo_cfg.stairs_ppo_cfg`)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch
from rsl_rl.algorithms import PPO

from faststair.rl.ppo_settings import ADAPTIVE_LR_BOUNDS
from faststair.rl.precision import PRECISIONS, Precision


class FastStairPPO(PPO):
  """rsl_rl's PPO plus

  - `refill_moments`: after a resume without Adam's moments (the compact checkpoint form),
    restore the adapted learning rate and run the next update at lr 0, so its minibatch steps
    fill the moments from real gradients without moving the policy
    (`faststair.rl.runner.FastStairRunner._reestimate_moments` gives the measurements);
  - ``update_precision="bf16"``: the update's matrix products in bfloat16 (autocast; AMX or
    AVX-512 BF16 on CPUs that have it, tensor cores on GPUs). The weights, Adam's moments and
    the gradients applied stay fp32, and every linear layer's output is cast back to fp32, so
    the arithmetic on it (the Gaussian's log-probabilities, the ratio exp(log pi - log pi_old),
    the KL of the adaptive schedule, the losses) runs in fp32 rather than accumulating bf16
    rounding. Its *inputs* are only bf16-accurate: the action mean carries a relative error
    of ~2^-9 from the rounded activations (measured on the committed stage-1 actor: 6.7e-4
    RMS on |mu| ~0.26, a log-ratio error of ~0.01 and a KL floor of ~7e-5 at std 0.34,
    against the schedule's 0.01). That floor grows as (|mu| / std)^2: with large means and
    a small std it reaches the schedule's target, which then stops raising the rate; fp32
    is the choice there. LoRA's adapter product (`faststair.rl.lora.LoRALinear`) is two bf16
    matmuls added to its base layer's fp32 output. Collection (`act`) stays fp32.
  """

  def __init__(
    self,
    *args,
    update_precision: Precision = "fp32",
    learning_rate_min: float = ADAPTIVE_LR_BOUNDS[0],
    **kwargs,
  ) -> None:
    if update_precision not in PRECISIONS:
      raise ValueError(
        f"update_precision must be one of {PRECISIONS} (auto is resolved before the "
        f"algorithm is built), got {update_precision!r}"
      )
    self.learning_rate_min = float(learning_rate_min)
    super().__init__(*args, **kwargs)
    self.update_precision = update_precision
    self._moments_only = False

  @property
  def learning_rate(self) -> float:
    """The step size in force. The adaptive schedule lowers it no further than
    `learning_rate_min` (rsl_rl's own floor is 1e-5, in its update loop: the floor is kept by
    this setter, which every adaptation goes through); a fixed schedule's rate and 0 (a
    moments-only update) pass as they are."""
    return self._learning_rate

  @learning_rate.setter
  def learning_rate(self, value: float) -> None:
    adaptive = getattr(self, "schedule", None) == "adaptive"
    floor = self.learning_rate_min if adaptive and value != 0.0 else 0.0
    self._learning_rate = max(float(value), floor)

  def set_learning_rate(self, learning_rate: float) -> None:
    """Continue at `learning_rate` (the adaptive schedule, if on, adapts it from there)."""
    self.learning_rate = float(learning_rate)
    for group in self.optimizer.param_groups:
      group["lr"] = self.learning_rate

  def refill_moments(self, learning_rate: float) -> None:
    """Restore `learning_rate` (the adaptive schedule's value the checkpoint recorded) and
    make the next `update` a moments-only one."""
    self.learning_rate = float(learning_rate)
    self._moments_only = True

  def update(self) -> dict:
    with self._precision():
      if not self._moments_only:
        return super().update()
      return self._moments_update()

  def _moments_update(self) -> dict:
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

  @contextlib.contextmanager
  def _precision(self) -> Iterator[None]:
    """bf16 autocast over the update, with fp32 outputs from every linear layer (forward
    hooks, removed on exit: the models are rsl_rl's or FastStair's, whichever the config
    names, and their ``forward`` is not touched)."""
    if self.update_precision == "fp32":
      yield
      return
    device_type = torch.device(self.device).type
    handles = [
      module.register_forward_hook(_output_to_fp32)
      for model in (self.actor, self.critic)
      for module in model.modules()
      if isinstance(module, torch.nn.Linear)
    ]
    try:
      # No weight-cast cache: it keeps the first forward's bf16 copies of the weights for the
      # whole region, and the region spans the optimiser steps, so every later minibatch
      # would see the first one's policy (tests/rl/test_ppo.py catches exactly this).
      with torch.autocast(device_type=device_type, dtype=torch.bfloat16, cache_enabled=False):
        yield
    finally:
      for handle in handles:
        handle.remove()


def _output_to_fp32(module: torch.nn.Module, inputs, output: torch.Tensor) -> torch.Tensor:
  return output.float()
