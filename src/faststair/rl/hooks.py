"""The `RunnerHook`s `faststair train` runs: its progress rows and line, the wall-time budget
(``--max-minutes``) and the per-checkpoint callback (a chunk's return). `faststair.rl.train`
passes them to `FastStairRunner` in this order: progress, budget, checkpoint callback.
`IterationPhases` times whole iterations by phase (`faststair bench env --ppo-iterations`)."""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from pathlib import Path

from faststair.rl.progress import PROGRESS_FILE, ProgressRow, append_row, progress_line
from faststair.rl.runner import FastStairRunner, Iteration, RunnerHook
from faststair.tasks.names import FOOTHOLD_COMMAND


class ProgressHook(RunnerHook):
  """After each iteration a row of ``stage_dir/progress.csv`` and one FastStair line
  (`progress_line`: a progress bar, the ETA and the numbers that matter; rsl_rl's own block
  before it only with ``--verbose``). Rank 0 only: the other workers' loggers write nothing."""

  def __init__(self, env, stage_dir: Path, stage: str) -> None:
    self.env, self.stage_dir, self.stage = env, Path(stage_dir), stage
    self.command = env.command_manager.get_term(FOOTHOLD_COMMAND)
    self.began: float | None = None
    """When this process's first iteration began (monotonic), for the ETA."""
    self._nvml = None

  def on_iteration(self, runner: FastStairRunner, iteration: Iteration) -> None:
    import torch

    if self.began is None:
      self.began = time.monotonic() - (iteration.collect_s + iteration.learn_s)
      cuda = str(runner.device).startswith("cuda")
      self._nvml = _nvml_handle(runner.device) if cuda else None
    if runner.logger.writer is None:
      return
    env, buf = self.env, runner.logger
    terrain = env.scene.terrain
    cuda = str(runner.device).startswith("cuda")
    loss = iteration.loss
    row = ProgressRow(
      iteration=iteration.it,
      env_steps=runner.env_steps,
      train_s=round(runner.train_s, 3),
      env_steps_per_s=iteration.env_steps / (iteration.collect_s + iteration.learn_s),
      mean_reward=statistics.mean(buf.rewbuffer) if buf.rewbuffer else math.nan,
      mean_episode_s=statistics.mean(buf.lenbuffer) * env.step_dt if buf.lenbuffer else math.nan,
      terrain_level=terrain.terrain_levels.float().mean().item() if terrain else math.nan,
      foothold_r=torch.exp(-10.0 * self.command.metrics["foot_to_reference_m"]).mean().item(),
      planner_ms=self.command.planner_ms,
      value_loss=loss.get("value", math.nan),
      surrogate_loss=loss.get("surrogate", math.nan),
      entropy=loss.get("entropy", math.nan),
      learning_rate=iteration.learning_rate,
      action_std=runner.alg.get_policy().output_std.mean().item(),
      gpu_mem_peak_mib=torch.cuda.max_memory_allocated(runner.device) / 2**20 if cuda else math.nan,
      gpu_mem_used_mib=_nvml_used_mib(self._nvml),
      time=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
      episodes_ended=float(iteration.episodes_ended),
      time_out_ratio=(
        iteration.time_outs / iteration.episodes_ended if iteration.episodes_ended else math.nan
      ),
      collect_s=round(iteration.collect_s, 4),
      learn_s=round(iteration.learn_s, 4),
    )
    append_row(self.stage_dir / PROGRESS_FILE, row)
    line = progress_line(
      self.stage,
      iteration.it,
      iteration.total_it,
      start=iteration.start_it,
      elapsed_s=time.monotonic() - self.began,
      env_steps_per_s=row.env_steps_per_s,
      mean_reward=row.mean_reward,
      terrain_level=row.terrain_level,
      foothold_r=row.foothold_r,
      planner_ms=row.planner_ms,
    )
    print(line, flush=True)


class BudgetHook(RunnerHook):
  """Stops training once another iteration and a checkpoint write (each timed on the last
  one, with a 50 % margin) would not fit in `budget_s` since `started` (monotonic): the
  runner then writes ``model_<it>.pt`` and returns, and ``--resume`` continues it."""

  MARGIN = 1.5

  def __init__(self, started: float, budget_s: float) -> None:
    self.started, self.budget_s = started, budget_s
    self.elapsed_s = 0.0
    """Seconds since `started` when the last decision was taken."""

  def should_stop(self, runner: FastStairRunner, iteration: Iteration) -> bool:
    self.elapsed_s = time.monotonic() - self.started
    next_s = iteration.collect_s + iteration.learn_s + runner.last_save_s
    return self.elapsed_s + self.MARGIN * next_s >= self.budget_s


class CheckpointCallback(RunnerHook):
  """Calls `fn` with each checkpoint rank 0 has written (a chunk refreshes its return)."""

  def __init__(self, fn: Callable[[Path], None]) -> None:
    self.fn = fn

  def on_checkpoint(self, runner: FastStairRunner, path: Path) -> None:
    self.fn(path)


def _nvml_handle(device: str):
  """An NVML handle of `device`'s GPU, or None where NVML (nvidia-ml-py) is not there."""
  try:
    import pynvml
    import torch

    pynvml.nvmlInit()
    # By UUID: NVML numbers the physical GPUs, torch those CUDA_VISIBLE_DEVICES lists.
    uuid = str(torch.cuda.get_device_properties(torch.device(device)).uuid)
    return pynvml.nvmlDeviceGetHandleByUUID(uuid if uuid.startswith("GPU-") else f"GPU-{uuid}")
  except Exception:  # device-wide memory is a nicety: training goes on without it
    return None


def _nvml_used_mib(handle) -> float:
  if handle is None:
    return math.nan
  import pynvml

  return pynvml.nvmlDeviceGetMemoryInfo(handle).used / 2**20


class IterationPhases(RunnerHook):
  """Every iteration's wall time by phase [s]: the runner's (`Iteration.phase_s`), the env
  phase split by the MuJoCo C engine's own clocks (``sim.phase_s``: sync, physics, rays; the
  rest of the env steps is ``env.managers``), ``checkpoint`` (the periodic save since the last
  iteration, `FastStairRunner.last_save_s`) and ``other``: the wall time between this hook's
  calls that no phase accounts for (rsl_rl's log, the other hooks), so each iteration's phases
  sum to its wall time. Pass it last. The first iteration has neither (nothing before it is
  timed) and `mean_ms` leaves it out. It records in the process it runs in: under several
  GPUs each worker has its own copy, and the caller's stays empty."""

  def __init__(self) -> None:
    self.iterations: list[dict[str, float]] = []
    self._last: float | None = None
    self._saved = False

  def on_iteration(self, runner: FastStairRunner, iteration: Iteration) -> None:
    now = time.perf_counter()
    split = dict(iteration.phase_s)
    engine = getattr(runner.env.unwrapped.sim, "phase_s", None)
    if engine is not None:
      for k, v in engine.items():
        split[f"env.{k}"] = v
      split["env.managers"] = split["env"] - sum(engine.values())
      engine.clear()
    if self._last is not None:
      split["checkpoint"] = runner.last_save_s if self._saved else 0.0
      split["other"] = now - self._last - sum(iteration.phase_s.values()) - split["checkpoint"]
    self.iterations.append(split)
    self._last, self._saved = now, False

  def on_checkpoint(self, runner: FastStairRunner, path: Path) -> None:
    self._saved = True  # its duration is `runner.last_save_s` once the save returns

  def mean_ms(self) -> dict[str, float]:
    """The mean of every iteration but the first, by phase [ms] (a phase an iteration lacks
    counts 0 there); an error with fewer than two iterations."""
    later = self.iterations[1:]
    if not later:
      raise ValueError(f"IterationPhases: {len(self.iterations)} iteration(s), at least 2 needed")
    keys = dict.fromkeys(k for i in later for k in i)
    return {k: 1e3 * sum(i.get(k, 0.0) for i in later) / len(later) for k in keys}
