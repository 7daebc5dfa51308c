"""The arithmetic of the PPO update (`faststair.rl.ppo.FastStairPPO`), as an option type that
the CLI can name without importing torch."""

from __future__ import annotations

from typing import Literal

UpdatePrecision = Literal["fp32", "bf16"]
"""fp32, or bf16: the update's matrix products in bfloat16 under autocast (AVX-512 BF16 or AMX
on CPUs that have them, tensor cores on GPUs); losses, ratio, KL, gradients applied and weights
in fp32."""
UPDATE_PRECISIONS: tuple[UpdatePrecision, ...] = ("fp32", "bf16")


def check_update_precision(precision: str, device: str) -> str | None:
  """Refuse a precision `device` cannot run (a `FastStairInputError` naming both), before any
  env is built; returns a warning line where it runs without native bf16 arithmetic: a GPU
  before compute capability 8 (Ampere), or a CPU without bf16 instructions
  (`cpu_has_native_bf16`). There the update is correct and likely slower than fp32 (8.5x
  slower on an AVX2-only EPYC, docs/engines.md; where bf16 is native, 2.6-2.8x faster)."""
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
  if not cpu_has_native_bf16():
    return (
      "--update-precision bf16: this CPU has no bfloat16 instructions (AVX-512 BF16, AMX, Arm "
      "BF16); the update runs emulated, likely slower than fp32"
    )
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
