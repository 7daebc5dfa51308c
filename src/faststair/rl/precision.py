"""The arithmetic of the PPO update (`faststair.rl.ppo.FastStairPPO`), as an option type that
the CLI can name without importing torch."""

from __future__ import annotations

from typing import Literal

UpdatePrecision = Literal["fp32", "bf16"]
"""fp32, or bf16: the update's matrix products in bfloat16 under autocast (AMX on CPUs that
have it, tensor cores on GPUs); losses, ratio, KL, gradients applied and weights in fp32."""
UPDATE_PRECISIONS: tuple[UpdatePrecision, ...] = ("fp32", "bf16")
