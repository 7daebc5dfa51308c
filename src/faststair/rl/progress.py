"""The per-iteration scalars of a training run, ``RUN_DIR/<stage>/progress.csv``: one row per PPO
iteration, appended as training goes and continued across resumes (the model card's curves
and a GPU chunk's report are read from it)."""

from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from faststair.utils.errors import FastStairInputError, InputFileNotFound

PROGRESS_FILE = "progress.csv"


@dataclass(kw_only=True)
class ProgressRow:
  """One PPO iteration."""

  iteration: int
  env_steps: int
  """Env steps since the stage started (all envs, all resumes)."""
  train_s: float
  """Training wall time since the stage started [s] (rollout + update, all resumes)."""
  env_steps_per_s: float
  """This iteration's throughput (rollout + update)."""
  mean_reward: float
  """Mean return of the last 100 episodes (rsl_rl's buffer); NaN before any ended."""
  mean_episode_s: float
  """Mean length of the last 100 episodes [s]; NaN before any ended."""
  terrain_level: float
  foothold_r: float
  """exp(-10 ||p_f - p_f^d||) averaged over envs at the last step (paper Eq. 9's kernel)."""
  planner_ms: float
  """Host time of the last planner call (launches only on CUDA; bench env synchronises)."""
  value_loss: float
  surrogate_loss: float
  entropy: float
  learning_rate: float
  action_std: float
  gpu_mem_peak_mib: float
  """torch's peak allocated CUDA memory in this process [MiB]; NaN on a CPU."""
  gpu_mem_used_mib: float
  """Device-wide used memory from NVML, torch and MuJoCo Warp together [MiB]; NaN if unknown."""
  time: str
  """Wall-clock time of the row (UTC, ISO 8601)."""
  episodes_ended: float
  """Episodes that ended during this iteration's rollout (this process's envs: rank 0's under
  several GPUs; NaN in rows written before the column existed)."""
  time_out_ratio: float
  """The fraction of those that ended by the time-out, the rest by a termination (a fall):
  0 while every episode ends in a fall; NaN when none ended."""
  collect_s: float
  """This iteration's rollout wall time [s]: the policy's actions, the env steps and the
  storage (rsl_rl's collection time; NaN in rows written before the column existed)."""
  learn_s: float
  """Its returns and update wall time [s] (rsl_rl's learning time; NaN likewise)."""

  @classmethod
  def columns(cls) -> list[str]:
    return [f.name for f in fields(cls)]


_COLUMNS = ProgressRow.columns()
LEGACY_COLUMNS = {
  tuple(_COLUMNS[:-4]): _COLUMNS[-4:],
  tuple(_COLUMNS[:-2]): _COLUMNS[-2:],
}
"""The headers of progress files written before the termination columns and before the
collect and learn times, each with the columns it lacks: those are read as NaN, and the file is
rewritten with the full header by the next `restart_at`."""


def append_row(path: Path, row: ProgressRow) -> None:
  """Append `row`, with a header if the file is new."""
  path = Path(path)
  new = not path.is_file()
  with path.open("a", newline="") as f:
    writer = csv.DictWriter(f, fieldnames=ProgressRow.columns())
    if new:
      writer.writeheader()
    writer.writerow(asdict(row))


def restart_at(path: Path, iteration: int) -> None:
  """Drop the rows from `iteration` on: a run resumed from an older checkpoint redoes them
  (called once when training starts, not per row)."""
  path = Path(path)
  if not path.is_file():
    return
  rows = read_progress(path)
  with path.open(newline="") as f:
    header = next(csv.reader(f), None)
  legacy = header is not None and tuple(header) in LEGACY_COLUMNS
  if legacy or (rows and rows[-1].iteration >= iteration):
    # (A legacy file gets the full header before rows with the new columns are appended.)
    write_progress(path, [r for r in rows if r.iteration < iteration])


def write_progress(path: Path, rows: list[ProgressRow]) -> None:
  from faststair.utils.io import atomic_path

  with atomic_path(Path(path)) as tmp, tmp.open("w", newline="") as f:
    writer = csv.DictWriter(f, fieldnames=ProgressRow.columns())
    writer.writeheader()
    writer.writerows(asdict(r) for r in rows)


def read_progress(path: Path) -> list[ProgressRow]:
  """The rows of a progress CSV; a header that is not `ProgressRow`'s is an error naming it."""
  path = Path(path)
  if not path.is_file():
    raise InputFileNotFound(f"no training progress at {path}")
  with path.open(newline="") as f:
    reader = csv.DictReader(f)
    missing = LEGACY_COLUMNS.get(tuple(reader.fieldnames or ()), ())
    if reader.fieldnames != ProgressRow.columns() and not missing:
      raise FastStairInputError(
        f"{path}: columns {reader.fieldnames} are not a FastStair progress file's "
        f"{ProgressRow.columns()}"
      )
    types = {f.name: f.type for f in fields(ProgressRow)}
    conv = {"int": int, "float": float, "str": str}
    rows = []
    for r in reader:
      line = reader.line_num  # the file's line (DictReader skips blank ones)
      if None in r:  # DictReader keeps a row's cells beyond the header under the key None
        raise FastStairInputError(
          f"{path}, line {line}: a malformed row ({len(r[None])} cells beyond the header's "
          f"{len(reader.fieldnames)})"
        )
      try:
        values = {k: conv[types[k]](v) for k, v in r.items()}
        values |= dict.fromkeys(missing, math.nan)
        rows.append(ProgressRow(**values))
      except (TypeError, ValueError) as e:  # a cut-short or hand-edited row
        raise FastStairInputError(f"{path}, line {line}: a malformed row ({e})") from None
    return rows


def nan_if_none(x: float | None) -> float:
  return math.nan if x is None else float(x)


def progress_line(
  stage: str,
  it: int,
  total: int,
  *,
  start: int,
  elapsed_s: float,
  env_steps_per_s: float,
  mean_reward: float,
  terrain_level: float,
  foothold_r: float,
  planner_ms: float,
  bar: int = 10,
) -> str:
  """The console's line for iteration `it` (0-based, of `total`) of `stage`:

  ``[faststair] pretrain it   12/3000 [..........]   0.4% ETA 1:23:45    8123 env-steps/s
  reward  -1.234  terrain 1.50  foothold r 0.500  planner 12.06 ms`` (one line).

  The count is of the iterations done (it + 1). This process began at iteration `start`
  (a resume begins later) and has run for `elapsed_s`: the ETA is that time per iteration
  times the iterations left. A number that is NaN (the reward before any episode ended, the
  terrain level without a curriculum) shows as "-", progress.csv keeps the NaN."""
  done = it + 1
  frac = min(max(done / total, 0.0), 1.0)
  filled = int(frac * bar)
  eta = elapsed_s / max(done - start, 1) * max(total - done, 0)
  return (
    f"[faststair] {stage} it {done:>{len(str(total))}}/{total} "
    f"[{'#' * filled}{'.' * (bar - filled)}] {100 * frac:5.1f}% ETA {_hms(eta)}  "
    f"{_num(env_steps_per_s, '6.0f')} env-steps/s  reward {_num(mean_reward, '7.3f')}  "
    f"terrain {_num(terrain_level, '4.2f')}  foothold r {_num(foothold_r, '5.3f')}  "
    f"planner {_num(planner_ms, '5.2f')} ms"
  )


def _num(x: float, spec: str) -> str:
  """`x` formatted by `spec`, or "-" as wide where it is NaN."""
  if math.isnan(x):
    return "-".rjust(len(format(0.0, spec)))
  return format(x, spec)


def _hms(seconds: float) -> str:
  """``H:MM:SS`` (hours past 24 go on counting); "-" when unknown."""
  if not math.isfinite(seconds):
    return "-"
  m, s = divmod(round(seconds), 60)
  h, m = divmod(m, 60)
  return f"{h}:{m:02d}:{s:02d}"
