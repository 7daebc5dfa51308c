"""The arithmetic of the PPO update (`faststair.rl.ppo.FastStairPPO`), as an option type that
the CLI can name without importing torch."""

from __future__ import annotations

from typing import Literal

Precision = Literal["fp32", "bf16"]
"""What an update runs in: fp32, or bf16 (the update's matrix products in bfloat16 under
autocast; losses, ratio, KL, gradients applied and weights in fp32)."""
PRECISIONS: tuple[Precision, ...] = ("fp32", "bf16")
UpdatePrecision = Literal["fp32", "bf16", "auto"]
"""The option: a `Precision`, or auto: bf16 where the device multiplies bfloat16 natively
(AVX-512 BF16, AMX or Arm BF16 on a CPU, compute capability >= 8 on a GPU), fp32 elsewhere.
auto is resolved once, on the device a run trains on (`resolve_update_precision`); what a run
records is the precision that took effect."""
UPDATE_PRECISIONS: tuple[UpdatePrecision, ...] = (*PRECISIONS, "auto")


def check_update_precision(precision: str, device: str) -> str | None:
  """Refuse a precision `device` cannot run (a `FastStairInputError` naming both), before any
  env is built; returns a warning line where bf16 runs without native bf16 arithmetic: a GPU
  before compute capability 8 (Ampere), or a CPU without bf16 instructions
  (`cpu_has_native_bf16`). There the update is correct and likely slower than fp32 (8.5x
  slower on an AVX2-only EPYC, docs/engines.md; where bf16 is native, 2.3-2.8x faster). auto
  gets no warning: it takes bf16 only where it is native."""
  from faststair.utils.errors import FastStairInputError

  if precision not in UPDATE_PRECISIONS:
    raise FastStairInputError(
      f"--update-precision must be one of {', '.join(UPDATE_PRECISIONS)}; got {precision!r}"
    )
  if precision != "bf16":
    return None
  if str(device).startswith("cuda"):
    import torch

    with torch.cuda.device(torch.device(device)):
      if not torch.cuda.is_bf16_supported(including_emulation=True):
        raise FastStairInputError(f"--update-precision bf16: {device} does not support bfloat16")
  gap = _no_native_bf16(device)
  return (
    None
    if gap is None
    else f"--update-precision bf16: {gap}; the update runs emulated, likely slower than fp32"
  )


def resolve_update_precision(precision: UpdatePrecision, device: str) -> Precision:
  """The precision an update on `device` runs in: `precision` itself, or for auto bf16 where
  `device` multiplies bfloat16 natively and fp32 elsewhere. Checked as
  `check_update_precision` checks it."""
  check_update_precision(precision, device)
  if precision != "auto":
    return precision
  return "bf16" if _no_native_bf16(device) is None else "fp32"


def _no_native_bf16(device: str) -> str | None:
  """Why `device` has no native bfloat16 arithmetic, or None where it has."""
  import torch

  if str(device).startswith("cuda"):
    cuda = torch.device(device)
    major, minor = torch.cuda.get_device_capability(cuda)
    if major < 8:
      return f"{device} (compute capability {major}.{minor}) has no native bfloat16"
    return None
  if not cpu_has_native_bf16():
    return "this CPU has no bfloat16 instructions (AVX-512 BF16, AMX, Arm BF16)"
  return None


NATIVE_BF16_FLAGS = ("avx512_bf16", "amx_bf16", "bf16", "sve_bf16")
"""CPU features (torch's capability report) that multiply bfloat16 natively: x86's AVX-512 BF16
and AMX BF16, Arm's BF16 and SVE BF16 (e.g. Graviton 3)."""


def cpu_has_native_bf16() -> bool:
  """This CPU multiplies bfloat16 natively (one of `NATIVE_BF16_FLAGS`), and oneDNN, which
  runs the update's bf16 products, can use it. oneDNN alone also says yes on AVX-512 without
  BF16, where it emulates the products."""
  import torch

  flags = torch.cpu.get_capabilities()
  native = any(flags.get(name) for name in NATIVE_BF16_FLAGS)
  return native and torch.ops.mkldnn._is_mkldnn_bf16_supported()
