"""Where training runs: one process (CPU or one GPU), or one worker per GPU through torchrunx,
the way mjlab's ``train`` launches (``mjlab.scripts.train.launch_training``).

``--gpu-ids`` means what it means to mjlab: indices into ``CUDA_VISIBLE_DEVICES`` (all GPUs
where it is unset), ``all``, or ``None`` for the CPU. Under torchrunx each worker runs on
``cuda:LOCAL_RANK`` with seed + RANK (different rollouts per GPU); rsl_rl all-reduces the
gradients, and only rank 0 writes checkpoints and logs.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from faststair.utils.errors import FastStairInputError

GpuIds = list[int] | Literal["all", "auto"] | None


@dataclass(frozen=True, kw_only=True)
class LaunchPlan:
  workers: int
  """Processes to run: 1 runs in this one; more go through torchrunx, one per GPU."""
  cuda_visible_devices: str | None
  """What ``CUDA_VISIBLE_DEVICES`` is set to for the workers; None: left as it is."""
  device: str
  """The torch device of a single process; workers use ``cuda:LOCAL_RANK``."""


def resolve_device(device: str) -> str:
  """``--device``: cpu, cuda, cuda:N, or auto (cuda:0 when CUDA is available)."""
  import torch

  if device == "auto":
    return "cuda:0" if torch.cuda.is_available() else "cpu"
  if device != "cpu" and not device.startswith("cuda"):
    raise FastStairInputError(f"--device must be cpu, cuda, cuda:N or auto, got {device!r}")
  if device.startswith("cuda") and not torch.cuda.is_available():
    raise FastStairInputError(
      f"--device {device}: no CUDA device is available here (use --device cpu)"
    )
  return device


def launch_plan(gpu_ids: GpuIds, device: str) -> LaunchPlan:
  """The plan for ``--gpu-ids`` / ``--device`` (``auto`` gpu ids: ``--device`` decides)."""
  if gpu_ids == "auto":
    return LaunchPlan(workers=1, cuda_visible_devices=None, device=resolve_device(device))
  if device != "auto":
    raise FastStairInputError(
      f"--device {device} and --gpu-ids {gpu_ids} both choose the device: give one of them"
    )
  if gpu_ids is None:
    return LaunchPlan(workers=1, cuda_visible_devices=None, device="cpu")
  visible = _visible_gpus()
  if gpu_ids == "all":
    selected = visible
  else:
    bad = [i for i in gpu_ids if not 0 <= i < len(visible)]
    if bad or not gpu_ids:
      raise FastStairInputError(
        f"--gpu-ids {gpu_ids}: {bad or 'none'} out of range; {len(visible)} GPUs are visible "
        f"(CUDA_VISIBLE_DEVICES={os.environ.get('CUDA_VISIBLE_DEVICES', '<unset>')})"
      )
    selected = [visible[i] for i in gpu_ids]
  indices = list(range(len(visible))) if gpu_ids == "all" else list(gpu_ids)
  if not selected:
    raise FastStairInputError(
      f"--gpu-ids {gpu_ids}: no GPU is visible here (use --gpu-ids None: CPU)"
    )
  if len(set(selected)) != len(selected):
    raise FastStairInputError(f"--gpu-ids {gpu_ids} names a GPU twice: {selected}")
  if len(selected) == 1:
    # One GPU: torch numbers the visible ones, so its index is the device; the environment is
    # left alone (a CUDA_VISIBLE_DEVICES set after CUDA started would be ignored).
    return LaunchPlan(workers=1, cuda_visible_devices=None, device=f"cuda:{indices[0]}")
  return LaunchPlan(
    workers=len(selected), cuda_visible_devices=",".join(map(str, selected)), device="cuda"
  )


def _visible_gpus() -> list[int | str]:
  """The GPUs ``CUDA_VISIBLE_DEVICES`` lists (ints, or MIG UUIDs), else all torch sees."""
  env = os.environ.get("CUDA_VISIBLE_DEVICES")
  if env is None:
    import torch

    return list(range(torch.cuda.device_count()))
  return [int(x) if x.strip().isdigit() else x.strip() for x in env.split(",") if x.strip()]


def worker_rank() -> tuple[int, int, int]:
  """(global rank, local rank, world size) of this process; (0, 0, 1) outside torchrun."""
  return (
    int(os.environ.get("RANK", "0")),
    int(os.environ.get("LOCAL_RANK", "0")),
    int(os.environ.get("WORLD_SIZE", "1")),
  )


def launch_workers(plan: LaunchPlan, fn: Callable, *args, launcher_cls=None):
  """Run ``fn(*args)`` in `plan.workers` processes, one per GPU, as mjlab's train does;
  returns rank 0's result. `launcher_cls` replaces ``torchrunx.Launcher`` (tests)."""
  import logging

  if launcher_cls is None:
    import torchrunx

    launcher_cls = torchrunx.Launcher
  from torchrunx import DEFAULT_ENV_VARS_FOR_COPY

  if plan.cuda_visible_devices is not None:
    os.environ["CUDA_VISIBLE_DEVICES"] = plan.cuda_visible_devices
  # torchrunx sends the workers' stdout to logging.
  logging.basicConfig(level=logging.INFO)
  print(f"[faststair] launching {plan.workers} workers (GPUs {plan.cuda_visible_devices})")
  result = launcher_cls(
    hostnames=["localhost"],
    workers_per_host=plan.workers,
    backend=None,  # rsl_rl initialises the process group itself (nccl)
    copy_env_vars=DEFAULT_ENV_VARS_FOR_COPY + ("MUJOCO*", "FASTSTAIR*"),
  ).run(fn, *args)
  return result.rank(0)
