"""Training in time-limited chunks (a scheduler's job limit, a preemptible GPU, a CPU machine
between other work), continued from the run committed under ``checkpoints/<robot>/``.

``faststair chunk run STAGE --minutes M`` (what ``scripts/gpu/train_chunk.sh`` calls in a GPU
job) copies the committed run to a work directory, measures the env throughput beside
mjlab's rough G1 task, trains STAGE with ``--resume --max-minutes`` for what is left of M, and
writes to ``--out``: the compact checkpoint, its ``contract.json``, the stage's ``progress.csv``
and a ``chunk.json`` (`ChunkReport`). ``faststair chunk commit DIR`` puts such a return into
``checkpoints/<robot>/<stage>/`` (one checkpoint per stage: the previous one is replaced),
appends the report to the stage's ``chunks.json`` and renders ``MODEL_CARD.md`` and
``curve.png``. See docs/gpu.md.
"""

from __future__ import annotations

import math
import shutil
import statistics
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import tyro

from faststair.rl.bench_result import BenchEnvResult
from faststair.rl.checkpoints import is_compact, load_checkpoint
from faststair.rl.contract import PolicyContract, contract_path
from faststair.rl.precision import PRECISIONS, Precision, resolve_update_precision
from faststair.rl.progress import PROGRESS_FILE, read_progress
from faststair.rl.recipe import ChunkRecipe, RunLaunches
from faststair.rl.run_options import EnvCount, MotionClips, RunOptions
from faststair.tasks.stages import Stage, StageSpec, stage_spec
from faststair.utils.clock import process_started_monotonic
from faststair.utils.errors import FastStairInputError, InputFileNotFound
from faststair.utils.fields import FieldError, Fields, read_json, reading
from faststair.utils.io import atomic_path, write_json_atomic
from faststair.utils.lock import run_dir_lock

REPORT_FILE = "chunk.json"
CHUNKS_FILE = "chunks.json"
CARD_FILE = "MODEL_CARD.md"
CURVE_FILE = "curve.png"
AFTER_STOP_S = 30.0
"""Seconds a chunk keeps for what follows the training's stop (a 17 MB save, env.close,
the compact copy): the training's own budget is the chunk's minus these."""
MAX_COMMITTED_BYTES = 10_000_000
"""A committed file's limit (and under what a job's output may hold)."""


@dataclass(kw_only=True)
class ChunkReport:
  """What one chunk did (``chunk.json``; a stage's ``chunks.json`` lists them in order)."""

  stage: str
  robot: str
  first_iteration: int
  """The first PPO iteration this chunk trained."""
  last_iteration: int
  """The iteration of the checkpoint it returned."""
  env_steps: int
  """The stage's env steps at the end of the chunk (all chunks)."""
  chunk_env_steps: int
  num_envs: int
  minutes: float
  """The chunk's wall-time budget [min]."""
  wall_s: float
  """The chunk's wall time, set-up, benchmark and training [s] (an adopted chunk: its training
  time, as `minutes`)."""
  train_s: float
  """Its training wall time (rollouts and updates) [s]."""
  device: str
  gpu_name: str | None
  env_steps_per_s: float
  """Median over the chunk's iterations, rollout and update."""
  planner_ms_per_step: float | None
  """CUDA-synchronised, from the benchmark at ``num_envs``."""
  gpu_mem_peak_mib: float | None
  """torch's peak allocation in the training process."""
  gpu_mem_used_mib: float | None
  """Device-wide peak (NVML), MuJoCo Warp's buffers included."""
  throughput_vs_mjlab: float | None
  """FastStair / mjlab's rough velocity task env-steps/s, same robot, N and device."""
  bench: dict | None = None
  """The benchmark's full result (``faststair bench env``, `BenchEnvResult.to_json`)."""
  checkpoint: str
  resumed_from: str | None
  date: str
  recipe: ChunkRecipe | None = None
  """The options it trained with; None in reports written before they were recorded (the
  G1's chunks 1-3: full disturbances and fp32 updates; see the stage's docs for the rest)."""
  adopted_from: str | None = None
  """The run directory whose iterations ``faststair chunk adopt`` took in (its recipe as the
  adopter stated it); None: trained by ``chunk run``."""

  def to_json(self) -> dict:
    data = asdict(self)
    if self.recipe is None:  # as the reports from before the field have it
      del data["recipe"]
    else:
      data["recipe"] = self.recipe.to_json()
    if self.adopted_from is None:  # likewise
      del data["adopted_from"]
    return data

  @classmethod
  def from_json(cls, data: dict, path: str = "") -> ChunkReport:
    """The report in `data` (at `path` in its file); every field typed, none filled in except
    ``bench`` (reports written before benchmarks were recorded have none)."""
    f = Fields(data, path)
    f.only((x.name for x in fields(cls)), "the report")
    bench = f.raw("bench") if "bench" in f else None
    if bench is not None and not isinstance(bench, dict):
      raise FieldError(f"{f.name('bench')} must be an object or null, got {bench!r}")
    return cls(
      stage=f.text("stage"),
      robot=f.text("robot"),
      first_iteration=f.integer("first_iteration", minimum=0),
      last_iteration=f.integer("last_iteration", minimum=0),
      env_steps=f.integer("env_steps", minimum=0),
      chunk_env_steps=f.integer("chunk_env_steps", minimum=0),
      num_envs=f.integer("num_envs", minimum=1),
      minutes=f.number("minutes"),
      wall_s=f.number("wall_s"),
      train_s=f.number("train_s"),
      device=f.text("device"),
      gpu_name=f.text_or_none("gpu_name"),
      env_steps_per_s=f.number("env_steps_per_s"),
      planner_ms_per_step=f.number_or_none("planner_ms_per_step"),
      gpu_mem_peak_mib=f.number_or_none("gpu_mem_peak_mib"),
      gpu_mem_used_mib=f.number_or_none("gpu_mem_used_mib"),
      throughput_vs_mjlab=f.number_or_none("throughput_vs_mjlab"),
      bench=bench,
      checkpoint=f.text("checkpoint"),
      resumed_from=f.text_or_none("resumed_from"),
      date=f.text("date"),
      recipe=(
        ChunkRecipe.from_json(f.raw("recipe"), f.name("recipe"))
        if "recipe" in f and f.raw("recipe") is not None
        else None
      ),
      adopted_from=f.text_or_none("adopted_from") if "adopted_from" in f else None,
    )

  @classmethod
  def read(cls, path: Path) -> ChunkReport:
    with reading(path):
      return cls.from_json(read_json(path, "chunk report"))


def read_reports(path: Path) -> list[ChunkReport]:
  """The reports of a stage's ``chunks.json``, in order."""
  with reading(path):
    f = Fields(read_json(path, "chunk list"))
    chunks = f.elements("chunks")
    return [ChunkReport.from_json(chunks.raw(k), chunks.name(k)) for k in chunks.keys()]


@dataclass(kw_only=True)
class ChunkRunArgs(RunOptions, EnvCount, MotionClips):
  """Train one stage for a wall-time budget, from the committed run, and write the return.
  Besides these, `faststair train`'s run options (`RunOptions`: engine, seed, recipe levers)."""

  stage: tyro.conf.Positional[Stage]
  minutes: float
  """Wall-time budget of this process [min], start-up, training and the return included."""
  checkpoints: Path = Path("checkpoints/g1")
  """The committed run directory (read only; copied to --work-dir)."""
  out: Path = Path("chunk_out")
  """Where the return goes (the job's output folder)."""
  work_dir: Path = Path("/tmp/faststair_chunk")
  """Where the chunk trains (its run directory is WORK_DIR/run, emptied first)."""
  iterations: int | None = None
  """The stage's total iterations; None: the paper preset's budget."""
  bench: Path | None = None
  """A `faststair bench env` result (JSON) of the same call, robot and envs, folded into the
  report (train_chunk.sh runs the benchmark first, in its own process)."""

  def run(self) -> ChunkReport:
    return run_chunk(self)


@dataclass(kw_only=True)
class ChunkCommitArgs:
  """Put a chunk's return into the committed run (one checkpoint per stage) with its card."""

  returned: tyro.conf.Positional[Path]
  """The folder a chunk wrote (its --out, copied back from the job)."""
  checkpoints: Path = Path("checkpoints/g1")

  def run(self) -> Path:
    return commit_chunk(self.returned, self.checkpoints)


@dataclass(kw_only=True)
class ChunkAdoptArgs(RunOptions, MotionClips):
  """Take iterations that ``faststair train`` ran in a run directory (the walking protocol's
  arms, docs/learning.md) into the committed run as its stage's next chunk: the run's checkpoint,
  compacted, its progress.csv up to it, and a report of the recipe those iterations trained
  with (naming the run it came from). ``train`` records each start and resume's run options
  and envs in ``params/launches.json``: the options given here must be those (the defaults
  for a run of the recipe's; ``--update-precision auto``: the run's), and iterations that two
  launches trained with different options are refused (adopt up to the change first).
  Iterations from before a run recorded its launches: their options as given here, their envs
  from ``params/env.yaml``. Refused, nothing changed, when the run does not continue the
  committed checkpoint (its progress differs up to it)."""

  stage_dir: tyro.conf.Positional[Path]
  """The run's stage directory (``RUN_DIR/<stage>``: checkpoints, progress.csv, contract.json)."""
  to_iteration: int | None = None
  """Adopt up to this iteration's checkpoint (None: the run's newest)."""
  checkpoints: Path = Path("checkpoints/g1")

  def run(self) -> Path:
    return adopt_run(self)


@dataclass(kw_only=True)
class ChunkCardArgs:
  """Render a committed stage's MODEL_CARD.md and curve.png again (after adding evaluations)."""

  stage: tyro.conf.Positional[Stage]
  checkpoints: Path = Path("checkpoints/g1")

  def run(self) -> Path:
    return render_card(self.checkpoints / self.stage)


def render_card(stage_dir: Path) -> Path:
  """``MODEL_CARD.md`` of a committed stage from what it holds: its contract, ``chunks.json``,
  ``progress.csv`` and its evaluations (``evals/<name>/results.json``, ``EVALUATION.md``)."""
  stage_dir = Path(stage_dir)
  if not (stage_dir / CHUNKS_FILE).is_file():
    raise InputFileNotFound(f"{stage_dir} is not a committed stage: no {CHUNKS_FILE}")
  contract = PolicyContract.read(contract_path(stage_dir))
  return write_model_card(
    stage_dir, contract, _read_reports(stage_dir), read_progress(stage_dir / PROGRESS_FILE)
  )


def newest(stage_dir: Path) -> Path | None:
  from faststair.rl.checkpoints import latest_checkpoint

  found = latest_checkpoint(stage_dir)
  return found.path if found else None


def seed_run_dir(checkpoints: Path, run_dir: Path, spec: StageSpec) -> dict[str, Path]:
  """Copy the committed stages into `run_dir` (what a resume and the inits need); returns the
  inits the stage `spec` starts from. A stage whose predecessors are not committed is refused.
  Whatever an earlier chunk left in `run_dir` (an earlier job's /tmp on the same host) is
  removed first: the committed run is the only starting point."""
  if run_dir.exists():
    for stage_dir in run_dir.iterdir():  # not while another chunk trains there
      if stage_dir.is_dir():
        with run_dir_lock(stage_dir):
          shutil.rmtree(stage_dir)
  run_dir.mkdir(parents=True, exist_ok=True)
  stage = spec.name
  for s in (stage, *spec.init_from):
    src = checkpoints / s
    ckpt = newest(src) if src.is_dir() else None
    if ckpt is None:
      continue
    dst = run_dir / s
    dst.mkdir(parents=True)
    PolicyContract.of_checkpoint(ckpt).write(dst)
    for name in (ckpt.name, PROGRESS_FILE):
      if (src / name).is_file():
        shutil.copy2(src / name, dst / name)
  inits = {}
  for s in spec.init_from:
    ckpt = newest(run_dir / s)
    if ckpt is None:
      raise FastStairInputError(
        f"stage {stage!r} starts from {s!r}, but {checkpoints / s} holds no checkpoint: "
        f"train {s} first"
      )
    inits[s] = ckpt
  return inits


def _check_chunk(args: ChunkRunArgs) -> tuple[StageSpec, str, Precision]:
  """The chunk's options, before any file is touched; returns its stage (resolved here, once),
  its device and its update precision (`--update-precision` resolved there)."""
  from faststair.engines import check_threads, resolve_engine
  from faststair.rl.launch import resolve_device

  if not args.minutes > 0:
    raise FastStairInputError(f"--minutes must be > 0, got {args.minutes}")
  args.check()
  spec = stage_spec(args.stage)
  args.check_motions_for(spec)
  if spec.fuses_experts:
    # Its compact form (both frozen experts and both critics, 11.6 MB for the G1) is over the
    # committed-file limit: refused before any training, not at commit.
    raise FastStairInputError(
      "the lora stage cannot be trained in chunks yet: its checkpoint is over 10 MB"
    )
  device = resolve_device(args.device)
  resolve_engine(args.engine, device)
  check_threads(args.threads)
  # train prints its warning; the chunk records what took effect
  precision = resolve_update_precision(args.update_precision, device)
  return spec, device, precision


def run_chunk(args: ChunkRunArgs) -> ChunkReport:
  from faststair.rl.pipeline import PRESETS
  from faststair.rl.train import stage_train_args, train_stage

  started = process_started_monotonic()
  spec, device, precision = _check_chunk(args)
  run_dir = args.work_dir / "run"
  inits = seed_run_dir(args.checkpoints, run_dir, spec)
  resumed = newest(run_dir / args.stage)
  first, steps_before, train_s_before = _counters(resumed)
  budget = args.iterations or PRESETS["paper"].iterations.get(args.stage)
  if budget is None:
    raise FastStairInputError(
      f"the paper preset has no budget for {args.stage!r}: give --iterations"
    )
  if first >= budget:
    raise FastStairInputError(
      f"{args.checkpoints / args.stage} already holds all {budget} iterations of {args.stage}: "
      "train the next stage"
    )
  args.out.mkdir(parents=True, exist_ok=True)
  bench = _read_bench(args.bench, args) if args.bench is not None else None
  # Training stops AFTER_STOP_S before the budget: the stop's checkpoint, closing the env and
  # writing the return come after it.
  train_min = args.minutes - AFTER_STOP_S / 60.0
  if (time.monotonic() - started) / 60.0 >= train_min:
    raise FastStairInputError(f"start-up used the whole {args.minutes} min: no training")
  train_args = stage_train_args(
    spec,
    args.motions,
    **{**args.run_options(), "device": device},  # as resolved for the report
    num_envs=args.num_envs,
    iterations=budget,
    run_dir=run_dir,
    resume=True,
    save_interval=50,
    max_minutes=train_min,
  )
  stage_dir = run_dir / args.stage
  context = _ReturnContext(
    args=args, stage_dir=stage_dir, first=first, steps_before=steps_before,
    train_s_before=train_s_before, bench=bench, resumed=resumed,
    fresh_actor=resumed is None and not inits, device=device, precision=precision,
    started=started,
  )  # fmt: skip
  # Every checkpoint refreshes the return, so a command killed at its time limit still brings
  # back the last one (at most save_interval iterations lost), not nothing.
  final = train_stage(spec, train_args, inits, started=started, on_checkpoint=context.write_return)
  report = context.write_return(final)
  size = (args.out / report.checkpoint).stat().st_size
  print(
    f"[faststair chunk] {args.stage}: iterations {first}..{report.last_iteration}, "
    f"{report.env_steps_per_s:.0f} env-steps/s, wrote {args.out / report.checkpoint} "
    f"({size / 1e6:.1f} MB)",
    flush=True,
  )
  return report


@dataclass(kw_only=True)
class _ReturnContext:
  """What a chunk's return is built from, besides the checkpoint."""

  args: ChunkRunArgs
  stage_dir: Path
  first: int
  steps_before: int
  train_s_before: float
  bench: BenchEnvResult | None
  resumed: Path | None
  fresh_actor: bool
  """Whether the chunk built its actor (no checkpoint of the stage, no init from another)."""
  device: str
  precision: Precision
  """The update's precision (``--update-precision`` resolved on `device`)."""
  started: float

  def write_return(self, checkpoint: Path) -> ChunkReport:
    """`checkpoint` (compact), contract.json, progress.csv and chunk.json into ``--out``, each
    atomically, replacing an earlier checkpoint there."""
    from faststair.rl.checkpoints import write_compact

    args, out = self.args, self.args.out
    compact = write_compact(checkpoint, out / checkpoint.name)
    for old in out.glob("model_*.pt"):
      if old != compact:
        old.unlink()
    PolicyContract.read(contract_path(self.stage_dir)).write(out)
    with atomic_path(out / PROGRESS_FILE) as tmp:
      shutil.copyfile(self.stage_dir / PROGRESS_FILE, tmp)
    rows = [r for r in read_progress(self.stage_dir / PROGRESS_FILE) if r.iteration >= self.first]
    last = rows[-1] if rows else None
    report = ChunkReport(
      stage=args.stage,
      robot=args.robot,
      first_iteration=self.first,
      last_iteration=int(load_checkpoint(compact)["iter"]),
      env_steps=last.env_steps if last else self.steps_before,
      chunk_env_steps=(last.env_steps if last else self.steps_before) - self.steps_before,
      num_envs=args.num_envs,
      minutes=args.minutes,
      wall_s=round(time.monotonic() - self.started, 1),
      train_s=round((last.train_s if last else self.train_s_before) - self.train_s_before, 1),
      device=self.device,
      gpu_name=_gpu_name(self.device),
      env_steps_per_s=statistics.median(r.env_steps_per_s for r in rows) if rows else math.nan,
      planner_ms_per_step=self.bench.planner_ms_per_step if self.bench is not None else None,
      gpu_mem_peak_mib=_finite_max(r.gpu_mem_peak_mib for r in rows),
      gpu_mem_used_mib=_finite_max(r.gpu_mem_used_mib for r in rows),
      throughput_vs_mjlab=self.bench.ratio if self.bench is not None else None,
      bench=self.bench.to_json() if self.bench is not None else None,
      checkpoint=compact.name,
      resumed_from=self.resumed.name if self.resumed else None,
      date=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
      recipe=ChunkRecipe.of(args, fresh_actor=self.fresh_actor, precision=self.precision),
    )
    write_json_atomic(out / REPORT_FILE, report.to_json())
    print(f"[faststair chunk] return updated: {compact.name}", flush=True)
    return report


def _read_bench(path: Path, args: ChunkRunArgs) -> BenchEnvResult:
  """A `faststair bench env` result, checked to be of this chunk's robot and envs."""
  try:
    bench = BenchEnvResult.read(path)
  except FastStairInputError as e:  # the message names the file; the prefix, the option
    raise type(e)(f"--bench: {e}") from None
  if (bench.robot, bench.num_envs) != (args.robot, args.num_envs):
    raise FastStairInputError(
      f"--bench {path} timed {bench.robot} at {bench.num_envs} envs, this chunk "
      f"trains {args.robot} at {args.num_envs}"
    )
  return bench


def _counters(checkpoint: Path | None) -> tuple[int, int, float]:
  """(next iteration, env steps, training seconds) of the run `checkpoint` ends; zeros if None.
  A checkpoint without FastStair's record is refused: its counters are unknown."""
  if checkpoint is None:
    return 0, 0, 0.0
  from faststair.rl.checkpoints import RunRecord

  state = load_checkpoint(checkpoint)
  record = RunRecord.of(state, checkpoint)
  if record is None:
    raise FastStairInputError(f"{checkpoint}: no FastStair run record in its infos")
  return int(state["iter"]) + 1, record.env_steps, record.train_s


def _finite_max(values) -> float | None:
  finite = [v for v in values if math.isfinite(v)]
  return max(finite) if finite else None


def _gpu_name(device: str) -> str | None:
  if not device.startswith("cuda"):
    return None
  import torch

  return torch.cuda.get_device_name(torch.device(device))


def commit_chunk(returned: Path, checkpoints: Path) -> Path:
  """Install a chunk's return as ``checkpoints/<stage>/``'s one checkpoint; returns it.

  Refused (nothing changed) when the return is incomplete, is not compact or is over the
  committed-file limit, is of another robot, or does not continue the committed checkpoint
  (a return from an older state would throw committed training away)."""
  returned, checkpoints = Path(returned), Path(checkpoints)
  # Its policy contract under either name: a job started before the rename returns kind.json
  # (committed below as contract.json).
  for path in (returned / REPORT_FILE, contract_path(returned), returned / PROGRESS_FILE):
    if not path.is_file():
      raise InputFileNotFound(f"{returned} is not a chunk's return: no {path.name}")
  report = ChunkReport.read(returned / REPORT_FILE)
  ckpt = returned / report.checkpoint
  state = load_checkpoint(ckpt)
  if not is_compact(state):
    raise FastStairInputError(
      f"{ckpt} holds optimiser moments: commit the compact form (chunk run)"
    )
  if ckpt.stat().st_size > MAX_COMMITTED_BYTES:
    raise FastStairInputError(
      f"{ckpt} is {ckpt.stat().st_size / 1e6:.1f} MB, over the {MAX_COMMITTED_BYTES / 1e6:g} MB "
      "a committed checkpoint may have"
    )
  contract = PolicyContract.of_checkpoint(ckpt)
  if contract.stage != report.stage or contract.robot != report.robot:
    raise FastStairInputError(
      f"{returned}: its policy contract is {contract.robot}/{contract.stage}, chunk.json "
      f"{report.robot}/{report.stage}"
    )
  stage_dir = checkpoints / report.stage
  committed = _continued(stage_dir, report, returned)
  rows = read_progress(returned / PROGRESS_FILE)
  if not rows or rows[-1].iteration != report.last_iteration:
    raise FastStairInputError(
      f"{returned / PROGRESS_FILE} does not end at iteration {report.last_iteration}"
    )

  stage_dir.mkdir(parents=True, exist_ok=True)
  target = stage_dir / ckpt.name
  with atomic_path(target) as tmp:
    shutil.copyfile(ckpt, tmp)
  contract = contract.with_init_from(
    {s: _relative_init(p, checkpoints) for s, p in contract.init_from.items()}
  )
  contract.write(stage_dir)  # contract.json; a legacy kind.json there is removed
  shutil.copy2(returned / PROGRESS_FILE, stage_dir / PROGRESS_FILE)
  reports = _read_reports(stage_dir) + [report]
  write_json_atomic(stage_dir / CHUNKS_FILE, {"chunks": [r.to_json() for r in reports]})
  if committed is not None and committed != target:
    committed.unlink()
  write_model_card(stage_dir, contract, reports, rows)
  print(f"[faststair chunk] committed {target} ({target.stat().st_size / 1e6:.1f} MB)")
  return target


def adopt_run(args: ChunkAdoptArgs) -> Path:
  """`ChunkAdoptArgs`: build the run's iterations after the committed checkpoint into a chunk's
  return and commit it (`commit_chunk`'s checks); returns the committed checkpoint."""
  import tempfile

  from faststair.rl.checkpoints import write_compact
  from faststair.rl.progress import write_progress

  args.check()
  run = Path(args.stage_dir)
  for path in (contract_path(run), run / PROGRESS_FILE):
    if not path.is_file():
      raise InputFileNotFound(f"{run} is not a training run's stage directory: no {path.name}")
  if args.to_iteration is None:
    ckpt = newest(run)
    if ckpt is None:
      raise InputFileNotFound(f"{run} holds no checkpoint")
  else:
    ckpt = run / f"model_{args.to_iteration}.pt"
    if not ckpt.is_file():
      raise InputFileNotFound(f"--to-iteration {args.to_iteration}: no {ckpt}")
  contract = PolicyContract.of_checkpoint(ckpt).require(ckpt, robot=args.robot)
  last = int(load_checkpoint(ckpt)["iter"])
  launches = RunLaunches.read(run)  # None: a run from before train recorded its launches
  if launches is not None and last < launches.first_recorded:
    launches = None  # iterations that ran before it: the options given, as for such a run
  if launches is None and args.update_precision not in PRECISIONS:
    raise FastStairInputError(
      f"--update-precision {args.update_precision}: give the precision the run's update took "
      f"({' or '.join(PRECISIONS)}; {run} records no launches up to iteration {last})"
    )
  rows = [r for r in read_progress(run / PROGRESS_FILE) if r.iteration <= last]
  if not rows or rows[-1].iteration != last:
    raise FastStairInputError(f"{run / PROGRESS_FILE} has no row for iteration {last}")
  stage_dir = args.checkpoints / contract.stage
  committed = newest(stage_dir) if stage_dir.is_dir() else None
  first = 0 if committed is None else int(load_checkpoint(committed)["iter"]) + 1
  before = [r for r in rows if r.iteration < first]
  if committed is not None:
    ours = [(r.iteration, r.env_steps) for r in read_progress(stage_dir / PROGRESS_FILE)]
    if [(r.iteration, r.env_steps) for r in before] != ours:
      raise FastStairInputError(
        f"{run} does not continue {committed}: its progress.csv differs from the committed "
        f"one up to iteration {first - 1}"
      )
  chunk = [r for r in rows if r.iteration >= first]
  if not chunk:
    raise FastStairInputError(f"{ckpt} is at or before the committed {committed}: nothing to adopt")
  steps_before, train_s_before = (before[-1].env_steps, before[-1].train_s) if before else (0, 0.0)
  recipe, num_envs = _adopted_recipe(args, run, launches, first, last)
  train_s = round(chunk[-1].train_s - train_s_before, 1)
  peak = _finite_max(r.gpu_mem_peak_mib for r in chunk)
  report = ChunkReport(
    stage=contract.stage,
    robot=args.robot,
    first_iteration=first,
    last_iteration=last,
    env_steps=chunk[-1].env_steps,
    chunk_env_steps=chunk[-1].env_steps - steps_before,
    num_envs=num_envs,
    minutes=round(train_s / 60.0, 1),
    wall_s=train_s,
    train_s=train_s,
    device="cpu" if peak is None else "cuda",  # a CPU run records no GPU memory
    gpu_name=None,
    env_steps_per_s=statistics.median(r.env_steps_per_s for r in chunk),
    planner_ms_per_step=None,
    gpu_mem_peak_mib=peak,
    gpu_mem_used_mib=_finite_max(r.gpu_mem_used_mib for r in chunk),
    throughput_vs_mjlab=None,
    checkpoint=ckpt.name,
    resumed_from=committed.name if committed else None,
    date=chunk[-1].time,
    recipe=recipe,
    adopted_from=run.as_posix(),
  )
  with tempfile.TemporaryDirectory(prefix="faststair_adopt_") as tmp:
    returned = Path(tmp)
    write_compact(ckpt, returned / ckpt.name)
    contract.write(returned)
    write_progress(returned / PROGRESS_FILE, rows)
    write_json_atomic(returned / REPORT_FILE, report.to_json())
    return commit_chunk(returned, args.checkpoints)


def _adopted_recipe(
  args: ChunkAdoptArgs, run: Path, launches: RunLaunches | None, first: int, last: int
) -> tuple[ChunkRecipe, int]:
  """(the recipe, the envs) of the run's iterations `first`..`last`: as its launches recorded
  them, where they did, with the options given checked against it (``--update-precision
  auto``: the run's); else the options given and the last launch's envs, which nothing in the
  run can check."""
  from faststair.rl.params import read_params

  if launches is None:
    num_envs = int(read_params(run, "env")["scene"]["num_envs"])
    return ChunkRecipe.of(args, fresh_actor=first == 0, precision=args.update_precision), num_envs
  recorded, num_envs = launches.recipe_of(first, last, run)
  given = ChunkRecipe.of(
    args,
    # The record decides whether the actor was built here (not resumed, nor an expert's or
    # LoRA's init): the given init options are checked only then.
    fresh_actor=recorded.init_std is not None,
    precision=recorded.update_precision
    if args.update_precision == "auto"
    else args.update_precision,
  )
  if differences := recorded.differences(given):
    raise FastStairInputError(
      f"{run} trained iterations {first}-{last} otherwise than the options given: "
      f"{', '.join(differences)} (the run's value in brackets, {RunLaunches.path(run)}); give "
      "the run's options"
    )
  return recorded, num_envs


def _continued(stage_dir: Path, report: ChunkReport, returned: Path) -> Path | None:
  """The committed checkpoint of `stage_dir` that the return `report` continues (None for
  an empty stage, which only a return from iteration 0 starts); an error when it is another
  robot's or the return does not start at its next iteration."""
  committed = newest(stage_dir) if stage_dir.is_dir() else None
  if committed is None:
    if report.first_iteration != 0:
      raise FastStairInputError(
        f"{stage_dir} is empty, but {returned} continues from iteration "
        f"{report.first_iteration - 1}"
      )
    return None
  committed_robot = PolicyContract.of_checkpoint(committed).robot
  if committed_robot != report.robot:
    raise FastStairInputError(f"{stage_dir} holds robot {committed_robot!r}, not {report.robot!r}")
  next_it = int(load_checkpoint(committed)["iter"]) + 1
  if report.first_iteration != next_it:
    raise FastStairInputError(
      f"{returned} trained from iteration {report.first_iteration}, but {committed} ends at "
      f"{next_it - 1}: it does not continue the committed run"
    )
  return committed


def _relative_init(path: str, checkpoints: Path) -> str:
  """An init's path as ``<stage>/<file>`` of the committed run (the job's /tmp path of a
  chunk means nothing elsewhere)."""
  p = Path(path)
  return f"{p.parent.name}/{p.name}" if p.parent.name else str(checkpoints / p)


def _read_reports(stage_dir: Path) -> list[ChunkReport]:
  path = stage_dir / CHUNKS_FILE
  return read_reports(path) if path.is_file() else []


EVALS_DIR = "evals"
"""A committed stage's evaluations: ``evals/<name>/`` is one `faststair eval --out`."""
EVALUATION_FILE = "EVALUATION.md"
"""`faststair report` of a committed stage's ``evals/``."""


def write_model_card(
  stage_dir: Path, contract: PolicyContract, reports: list[ChunkReport], rows
) -> Path:
  """``MODEL_CARD.md`` and ``curve.png`` of a committed stage, from its chunks and progress."""
  _plot_curves(rows, stage_dir / CURVE_FILE)
  last = rows[-1]
  gpus = sorted({r.gpu_name or r.device for r in reports})
  evals = sorted(p.parent.name for p in stage_dir.glob(f"{EVALS_DIR}/*/results.json"))
  lines = [
    f"# FastStair {contract.robot} / {contract.stage}",
    "",
    f"- stage: `{contract.stage}` (paper Sec. III-B; reward weights Table I), robot "
    f"`{contract.robot}`, actor {contract.actor.TAG} {list(contract.actor.hidden_dims)} at "
    f"{contract.control.hz:g} Hz",
    f"- engine of the latest chunk: `{contract.engine}` "
    f"({'MuJoCo C in threads' if contract.engine == 'mujoco' else 'mjlab, MuJoCo Warp'}; "
    "docs/engines.md)",
    f"- iterations: {last.iteration + 1} (checkpoint `{reports[-1].checkpoint}`), "
    f"env steps: {last.env_steps:,}",
    f"- training wall time: {last.train_s / 3600:.2f} h over {len(reports)} chunk(s), on "
    f"{', '.join(gpus)}",
    f"- last iteration: mean return {last.mean_reward:.3f}, episode {last.mean_episode_s:.1f} s, "
    f"terrain level {last.terrain_level:.2f}, foothold reward {last.foothold_r:.3f}, "
    f"action std {last.action_std:.3f}, learning rate {last.learning_rate:.2e}",
    "- form: compact (weights and normalisers, no optimiser moments: a resume re-estimates "
    "them, see docs/gpu.md)",
    "",
    f"![learning curves]({CURVE_FILE})",
    "",
    "## Chunks",
    "",
    "| date | device | envs | iterations | env-steps/s | planner ms/step | peak GPU MiB "
    "(torch / device) | vs mjlab rough | wall s | options |",
    "|---|---|---|---|---|---|---|---|---|---|",
  ]
  for r in reports:
    lines.append(
      f"| {r.date} | {r.gpu_name or r.device} | {r.num_envs} | {r.first_iteration}-"
      f"{r.last_iteration} | {r.env_steps_per_s:.0f} | {_fmt(r.planner_ms_per_step, '.2f')} | "
      f"{_fmt(r.gpu_mem_peak_mib, '.0f')} / {_fmt(r.gpu_mem_used_mib, '.0f')} | "
      f"{_fmt(r.throughput_vs_mjlab, '.3f')} | {r.wall_s:.0f} | "
      f"{r.recipe.summary() if r.recipe else 'not recorded'}"
      f"{f'; adopted from `{r.adopted_from}`' if r.adopted_from else ''} |"
    )
  lines += ["", "## Evaluation", ""]
  if evals:
    names = ", ".join(f"`{e}`" for e in evals)
    lines.append(f"`{EVALS_DIR}/<name>/results.json`, each with its command line: {names}.")
    if (stage_dir / EVALUATION_FILE).is_file():
      lines.append(f"Gathered in [{EVALUATION_FILE}]({EVALUATION_FILE}) (`faststair report`).")
  else:
    # The stage as the repository names it (checkpoints/g1/pretrain), not a machine's path.
    here = stage_dir.as_posix() if not stage_dir.is_absolute() else stage_dir.name
    lines += [
      f"Not evaluated yet: `faststair eval ... --out {here}/{EVALS_DIR}/<name>`, then "
      f"`faststair report {here}/{EVALS_DIR} --out {here}/{EVALUATION_FILE}` and "
      f"`faststair chunk card {stage_dir.name}`."
    ]
  path = stage_dir / CARD_FILE
  path.write_text("\n".join(lines) + "\n")
  return path


def _fmt(x: float | None, spec: str) -> str:
  return "-" if x is None else format(x, spec)


def _plot_curves(rows, path: Path) -> None:
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  steps = [r.env_steps / 1e6 for r in rows]
  panels = (
    ("mean_reward", "mean return"),
    ("mean_episode_s", "episode length [s]"),
    ("terrain_level", "terrain level"),
    ("foothold_r", "foothold reward exp(-10 e)"),
  )
  fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3), constrained_layout=True)
  for ax, (key, label) in zip(axes, panels, strict=True):
    ax.plot(steps, [getattr(r, key) for r in rows])
    ax.set_xlabel("env steps [M]")
    ax.set_title(label)
    ax.grid(alpha=0.3)
  fig.savefig(path, dpi=80)
  plt.close(fig)
