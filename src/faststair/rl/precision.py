"""The arithmetic of the PPO update (`faststair.rl.ppo.FastStairPPO`), as an option type that
the CLI can name without importing torch."""

from __future__ import annotations

from typing import Literal

UpdatePrecision = Literal["fp32", "bf16"]
"""fp32, or bf16: the update's matrix products in bfloat16 under autocast (AMX on CPUs that
have it, tensor cores on GPUs); losses, ratio, KL, gradients applied and weights in fp32."""
UPDATE_PRECISIONS: tuple[UpdatePrecision, ...] = ("fp32", "bf16")


def check_update_precision(precision: str, device: str) -> str | None:
  """Refuse a precision `device` cannot run (a `FastStairInputError` naming both), before any
  env is built; returns a warning line where it runs without native bf16 arithmetic: a GPU
  before compute capability 8 (Ampere), or a CPU for which oneDNN reports no bf16 support
  (this test is oneDNN's, not a check of AMX or AVX-512 BF16 as such). There the update is
  correct and likely slower than fp32."""
  from faststair.utils.errors import FastStairInputError

  if precision not in UPDATE_PRECISIONS:
    raise FastStairInputError(
      f"--update-precision must be one of {', '.join(UPDATE_PRECISIONS)}; got {precision!r}"
    )
  if precision == "fp32":
    return None
  import torch

  if str(device).startswith("cuda"):
    cuda = torch.device(device)
    with torch.cuda.device(cuda):
      if not torch.cuda.is_bf16_supported(including_emulation=True):
        raise FastStairInputError(f"--update-precision bf16: {device} does not support bfloat16")
    major, minor = torch.cuda.get_device_capability(cuda)
    if major < 8:
      return (
        f"--update-precision bf16: {device} (compute capability {major}.{minor}) has no native "
        "bfloat16; the update runs emulated, likely slower than fp32"
      )
    return None
  if not torch.ops.mkldnn._is_mkldnn_bf16_supported():
    return (
      "--update-precision bf16: oneDNN reports no bfloat16 support on this CPU; the update "
      "runs emulated, likely slower than fp32"
    )
  return None
