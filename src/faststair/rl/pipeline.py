"""`faststair pipeline`: stage 1, both experts, the LoRA stage, in order, resumable; with
``--with-baselines`` then the paper's comparison policies (Baseline, Pre-trained, AMP).

Each stage trains under ``RUN_DIR/<stage>/`` from the previous stages' final checkpoints; a
stage that already reached its iteration budget is skipped, one that was interrupted resumes.
The run ends with the unified policy exported to ``RUN_DIR/policy.onnx`` and a
``RUN_DIR/pipeline.json`` (`PipelineSummary`) listing each stage's final checkpoint, which
`faststair report` reads.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from faststair.rl.run_options import MotionClips, RunDir, RunOptions, TimeBudget
from faststair.tasks.stages import BASELINES, STAGE_SPECS, STAGES
from faststair.utils.clock import process_started_monotonic
from faststair.utils.errors import FastStairInputError
from faststair.utils.fields import FieldError, Fields, read_json, reading
from faststair.utils.io import write_json_atomic

PIPELINE_FILE = "pipeline.json"

_now = time.monotonic
"""The pipeline's clock for its --max-minutes decisions (a test advances it)."""


PresetName = Literal["smoke", "cpu", "paper"]


@dataclass(kw_only=True, frozen=True)
class Preset:
  """A pipeline's scale: its envs, iterations and perturbations. The task's terms, the walk
  levers and PPO are the same in every preset: the options' defaults."""

  num_envs: int
  iterations: dict[str, int]
  """PPO iterations per stage (24 env steps per environment each)."""
  disturbance_scale: float = 1.0
  """The pushes' and impulses' scale where ``--disturbance-scale`` is not given."""

  def run_options(self, args: RunOptions) -> dict[str, Any]:
    """The run options every stage of a run at this scale trains with: `args`', with this
    preset's disturbance scale where ``--disturbance-scale`` was not given."""
    options = args.run_options()
    if args.disturbance_scale is None:
      options["disturbance_scale"] = self.disturbance_scale
    return options


FULL_ITERATIONS = {
  "pretrain": 6000,
  "expert-low": 3000,
  "expert-high": 3000,
  "lora": 2000,
  "baseline": 14000,
  "stage1-only": 14000,
  "amp": 14000,
}
"""The cpu and paper presets' iterations per stage. The paper gives no iteration counts; at
4096 envs these give stage 1 ~590 M env steps (24 x 4096 per iteration), each expert ~295 M
and the LoRA fine-tuning ~200 M: ~1.4 G env steps in all. Each comparison policy gets as many
env steps as the whole chain (14,000 iterations), so none is behind on samples."""

PRESETS: dict[str, Preset] = {
  # A CPU smoke run of the whole chain: a couple of minutes on a 2-core machine.
  "smoke": Preset(
    num_envs=8,
    iterations={
      "pretrain": 3,
      "expert-low": 2,
      "expert-high": 2,
      "lora": 2,
      "baseline": 2,
      "stage1-only": 2,
      "amp": 2,
    },
  ),
  # The CPU engine's scale: the recipe the walking protocol trained, at its 512 envs and without
  # the perturbations, which a CPU's sample budget cannot afford (docs/learning.md). Stage 1's
  # 6000 iterations are 74 M env steps (the protocol's G1 met M1 at 41 M); the later stages
  # and the comparison policies keep the paper preset's iterations. Days on a 2-core machine:
  # run it in --max-minutes chunks, each resuming where the last one stopped.
  "cpu": Preset(
    num_envs=512,
    disturbance_scale=0.0,
    iterations=FULL_ITERATIONS,
  ),
  # The paper's scale: 4096 environments, the full budgets.
  "paper": Preset(
    num_envs=4096,
    iterations=FULL_ITERATIONS,
  ),
}


@dataclass(kw_only=True)
class PipelineArgs(RunOptions, RunDir, MotionClips, TimeBudget):
  """Run the three training stages in order (resuming where a previous run stopped) and export.
  `faststair train`'s run options (`RunOptions`) apply to every stage."""

  preset: PresetName = "smoke"
  """smoke: a few iterations on 8 envs (minutes); cpu: the CPU engine's 512 envs, no
  perturbations, in --max-minutes chunks (days on 2 cores); paper: 4096 envs, full budgets
  (a GPU). The terms, walk levers and PPO are the same in each."""
  iterations: dict[str, int] = field(default_factory=dict)
  """Override a preset's iterations per stage, e.g. --iterations pretrain 100 lora 50."""
  with_baselines: bool = False
  """Then train the paper's comparison policies from scratch (Sec. IV-E): baseline,
  stage1-only and amp (`faststair train amp`, on --motions)."""

  def run(self) -> dict[str, Path]:
    return run_pipeline(self)


@dataclass(kw_only=True, frozen=True)
class PipelineSummary:
  """What a finished `faststair pipeline` run trained and exported (``RUN_DIR/pipeline.json``)."""

  preset: PresetName
  budgets: Mapping[str, int]
  """PPO iterations per stage: the preset's, with ``--iterations``' overrides."""
  stages: Mapping[str, str]
  """Each stage's final checkpoint (its path), in training order."""
  policy: str
  """The exported unified policy's path."""

  def __post_init__(self) -> None:
    # Every stage trained was given its budget: a stage without one is another run's file.
    if unbudgeted := [s for s in self.stages if s not in self.budgets]:
      raise FieldError(f"stages {unbudgeted} have no entry in budgets")

  def to_json(self) -> dict[str, Any]:
    return {
      "preset": self.preset,
      "budgets": dict(self.budgets),
      "stages": dict(self.stages),
      "policy": self.policy,
    }

  @classmethod
  def from_json(cls, d: Any, source: Path | str = PIPELINE_FILE) -> PipelineSummary:
    """The summary in `d` (a parsed pipeline.json); a missing or malformed field is an error
    naming `source` and the field."""
    with reading(source):
      f = Fields(d)
      budgets, stages = f.obj("budgets"), f.obj("stages")
      return cls(
        preset=f.choice("preset", tuple(PRESETS)),
        budgets={s: budgets.integer(s, minimum=0) for s in budgets.keys()},
        stages={s: stages.text(s) for s in stages.keys()},
        policy=f.text("policy"),
      )

  def write(self, run_dir: Path) -> Path:
    """Write ``run_dir/pipeline.json`` atomically; returns its path."""
    path = Path(run_dir) / PIPELINE_FILE
    write_json_atomic(path, self.to_json())
    return path

  @classmethod
  def read(cls, path: Path) -> PipelineSummary:
    """The summary in a pipeline.json file."""
    return cls.from_json(read_json(path, "pipeline summary"), path)


def run_pipeline(args: PipelineArgs) -> dict[str, Path]:
  """Train each stage of the run in order (resuming), export stage 3, then the comparison
  policies; returns each stage's final checkpoint. With ``--max-minutes`` a stage the budget
  stops short ends the run there, with what it trained so far, and so does a next stage that
  the time left could not build and run an iteration of (the same command resumes)."""
  from faststair.rl.export import export_policy
  from faststair.rl.hooks import BudgetHook
  from faststair.rl.train import stage_train_args, train_stage

  args.check_budget()
  args.check()
  preset = PRESETS[args.preset]
  order = STAGES + (BASELINES if args.with_baselines else ())
  unknown = set(args.iterations) - set(order)
  if unknown:
    raise FastStairInputError(
      f"--iterations names stages this run does not train {sorted(unknown)}; it trains "
      f"{list(order)}"
    )
  if args.with_baselines:
    args.check_motions()  # the clips are there before hours of stage 1
  elif args.motions is not None:
    raise FastStairInputError(f"--motions {args.motions} is read with --with-baselines only")
  budgets = {s: n for s, n in {**preset.iterations, **args.iterations}.items() if s in order}
  options = preset.run_options(args)
  finals: dict[str, Path] = {}
  policy: Path | None = None
  started = process_started_monotonic()  # where `train`'s --max-minutes budget counts from
  start_cost_s: float | None = None  # a stage's env build and first iteration, as the last took
  for stage in order:
    spec = STAGE_SPECS[stage]  # `order`: names from STAGES and BASELINES
    before = _iterations_done(args.run_dir / stage)
    if args.max_minutes is not None and start_cost_s is not None and before < budgets[stage]:
      # `train` checks its budget after each iteration, so a stage started with less time left
      # than its start-up and one iteration would overrun it: the run ends before it instead.
      left_s = 60.0 * args.max_minutes - (_now() - started)
      if left_s < BudgetHook.MARGIN * start_cost_s:
        print(
          f"[faststair pipeline] --max-minutes {args.max_minutes:g}: {max(left_s, 0):.0f} s "
          f"left, stage {stage} needs ~{start_cost_s:.0f} s to build its envs and run an "
          "iteration; run the same command to continue",
          flush=True,
        )
        return finals
    print(f"[faststair pipeline] stage {stage}: {budgets[stage]} iterations", flush=True)
    stage_started = _now()
    train_args = stage_train_args(
      spec,
      args.motions,
      **options,
      num_envs=preset.num_envs,
      iterations=budgets[stage],
      run_dir=args.run_dir,
      resume=True,
      save_interval=max(1, min(50, budgets[stage] // 4)),
      max_minutes=args.max_minutes,
    )
    finals[stage] = train_stage(spec, train_args, {s: finals[s] for s in spec.init_from})
    done = _iterations_done(args.run_dir / stage)
    if done > before:
      start_cost_s = _start_cost_s(args.run_dir / stage, _now() - stage_started, done - before)
    if args.max_minutes is not None and done < budgets[stage]:
      # Stopped by --max-minutes: the next stage must not start from an unfinished one.
      print(
        f"[faststair pipeline] --max-minutes {args.max_minutes:g} reached in stage {stage} "
        f"({done} of {budgets[stage]} iterations); run the same command to continue",
        flush=True,
      )
      return finals
    if stage == STAGES[-1]:
      # Stage 3 is the one deployed, exported (and the summary written) before any
      # comparison policy trains: a baseline that fails loses nothing of FastStair's.
      policy = export_policy(finals[stage], args.run_dir / "policy.onnx")
    if policy is not None:  # rewritten after each comparison policy, which it then lists
      PipelineSummary(
        preset=args.preset,
        budgets={s: budgets[s] for s in finals},
        stages={s: str(p) for s, p in finals.items()},
        policy=str(policy),
      ).write(args.run_dir)
  print(f"[faststair pipeline] done: {policy}")
  return finals


def _iterations_done(stage_dir: Path) -> int:
  """Iterations a stage directory holds: ``model_<N>.pt`` is iterations 0..N; 0 with none."""
  from faststair.rl.checkpoints import latest_checkpoint

  reached = latest_checkpoint(stage_dir)
  return 0 if reached is None else reached.iteration + 1


def _start_cost_s(stage_dir: Path, wall_s: float, iterations: int) -> float:
  """What starting a stage costs [s], from one that just ran `iterations` in `wall_s`: its
  wall time less all but one of its iterations (each as long as its last, progress.csv's
  collect + learn), i.e. its env build, the resume and one iteration."""
  from faststair.rl.progress import PROGRESS_FILE, read_progress

  rows = read_progress(stage_dir / PROGRESS_FILE)
  iteration_s = rows[-1].collect_s + rows[-1].learn_s if rows else 0.0
  return max(wall_s - (iterations - 1) * iteration_s, iteration_s)
