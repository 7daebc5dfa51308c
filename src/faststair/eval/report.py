"""`faststair report RUN_DIR`: one Markdown page from a run's evaluation and sim-to-sim results.

It reads every ``RUN_DIR/**/results.json`` written by `faststair eval` and every
``RUN_DIR/**/{stairs15,tower}.json`` written by `faststair sim2sim`, and writes
``RUN_DIR/report.md``: a table like the paper's per experiment, the figures beside them and the
exact command that made each.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import tyro

from faststair.engines import ENGINE_WORDS
from faststair.eval import staircase
from faststair.eval.results import (
  RESULTS_FILE,
  EvalResults,
  FootholdEval,
  FootholdPoint,
  SpeedsRun,
  SuccessEval,
  SuccessPoint,
  VelocityEval,
  VelocityRun,
  speed_key,
)
from faststair.rl.pipeline import PIPELINE_FILE, PipelineSummary
from faststair.rl.sim2sim_result import SCENES, Sim2SimResult, TowerOutcome
from faststair.utils.checks import output_file
from faststair.utils.errors import FastStairInputError, InputFileNotFound, InputNotADirectory


@dataclass(kw_only=True)
class ReportArgs:
  """Gather a run's eval and sim2sim results into RUN_DIR/report.md."""

  run_dir: tyro.conf.Positional[Path]
  out: Path | None = None
  """Output file (default: RUN_DIR/report.md)."""

  def run(self) -> Path:
    return write_report(self.run_dir, self.out)


def _fmt(x, pct=False) -> str:
  if x is None or (isinstance(x, float) and x != x):
    return "n/a"
  return f"{100 * x:.1f} %" if pct else f"{x:.3f}"


def _policy_cell(res: EvalResults, name: str, run: SpeedsRun | VelocityRun) -> str:
  """The policy's name, and the engine that stepped it where the file says (`engine_of`)."""
  engine = res.engine_of(run)
  return f"{name} on {ENGINE_WORDS[engine]}" if engine is not None else name


def _success_cell(p: SuccessPoint) -> str:
  reach = f" ({p.median_reach_m:.1f} m)" if p.median_reach_m is not None else ""
  return _fmt(p.success_ratio, pct=True) + reach


def _foothold_cell(r: FootholdPoint) -> str:
  return f"{_fmt(r.mean_m)} ({r.touchdowns}, {r.late_touchdowns} late)"


def _section_eval(res: EvalResults, path: Path, base: Path) -> list[str]:
  setup, ex = res.setup, res.experiment
  fig = os.path.relpath(path.parent / f"{res.kind}.png", base)
  lines = []
  if isinstance(ex, SuccessEval):
    speeds = res.speeds()
    lines += [
      f"### Traversal success, {100 * setup.step_height:.0f} cm stairs ({ex.direction}), "
      f"{setup.num_robots} robots, {setup.duration:g} s",
      "",
      "| policy | " + " | ".join(f"{speed_key(s)} m/s" for s in speeds) + " |",
      "|---|" + "---|" * len(speeds),
    ]
    for name, r in ex.policies.items():
      cells = (_success_cell(r.by_speed[s]) for s in speeds)
      lines.append(f"| {_policy_cell(res, name, r)} | " + " | ".join(cells) + " |")
    if any(p.median_reach_m is not None for r in ex.policies.values() for p in r.by_speed.values()):
      lines += [
        "",
        "In brackets: the median reach, how far from the staircase's centre the robots' bases "
        f"got in their first episode, max(|x|, |y|) [m]. The flights lead from the central "
        f"platform's edge, {staircase.PLATFORM_WIDTH_M / 2:g} m out, to {staircase.EDGE_M:g} m, "
        "the success line.",
      ]
  elif isinstance(ex, VelocityEval):
    lines += [
      f"### Velocity tracking, v_x ~ U{ex.vx_range} every {ex.resample_s:g} s, {ex.ground(setup)}",
      "",
      "| policy | median MAE [m/s] | mean MAE [m/s] | fell | trials |",
      "|---|---|---|---|---|",
    ]
    for name, r in ex.policies.items():
      lines.append(
        f"| {_policy_cell(res, name, r)} | {_fmt(r.median_mae)} | {_fmt(r.mean_mae)} | "
        f"{100 * r.fall_ratio:.1f} % | "
        f"{len(r.mae)} |"
      )
  else:
    assert isinstance(ex, FootholdEval)
    speeds = res.speeds()
    lines += [
      "### Foothold tracking (mean planar error [m])",
      "",
      "Every touchdown against the target planned for its swing; in brackets the touchdowns and,",
      "of them, the late ones (landed after the gait clock had switched feet).",
      "",
      "| policy | " + " | ".join(f"{speed_key(s)} m/s" for s in speeds) + " |",
      "|---|" + "---|" * len(speeds),
    ]
    for name, r in ex.policies.items():
      cells = (_foothold_cell(r.by_speed[s]) for s in speeds)
      lines.append(f"| {_policy_cell(res, name, r)} | " + " | ".join(cells) + " |")
  lines += ["", f"![{res.kind}]({fig})", ""]
  if res.command:
    lines += ["```bash", res.command, "```", ""]
  return lines


def _section_sim2sim(res: Sim2SimResult, path: Path, base: Path) -> list[str]:
  fig = os.path.relpath(path.with_suffix(".png"), base)
  rows = [
    ("control rate", f"{res.control_rate_hz:.0f} Hz"),
    ("real-time factor", f"{res.real_time_factor:.2f}"),
    ("deadline misses", str(res.deadline_misses)),
    (
      "policy inference per control step",
      f"{res.compute_ms_mean:.2f} ms (max {res.compute_ms_max:.2f})",
    ),
    ("peak forward speed", f"{res.peak_speed_mps:.2f} m/s"),
    ("fell", f"at {res.fell_at_s:.2f} s" if res.fell else "no"),
  ]
  if res.engine is not None:
    rows.append(("engine", ENGINE_WORDS[res.engine]))
  o = res.outcome
  if isinstance(o, TowerOutcome):
    title = f"### Tower: {o.steps} steps x {100 * o.rise_m:.0f} cm (the paper: 12 s)"
    top = f"yes, in {o.time_to_top_s:.1f} s" if o.reached_top else "no"
    rows.insert(0, ("reached the top", top))
  else:
    title = f"### MuJoCo sim-to-sim, {100 * o.rise_m:.0f} cm stairs, 0 -> 1.6 -> 0 m/s"
    rows.insert(0, ("passed ascent and descent", "yes" if o.passed_descent else "no"))
  lines = [
    title,
    "",
    "| | |",
    "|---|---|",
    *(f"| {k} | {v} |" for k, v in rows),
    "",
    f"![{res.scene}]({fig})",
    "",
  ]
  if res.command:
    lines += ["```bash", res.command, "```", ""]
  return lines


def write_report(run_dir: Path, out: Path | None = None) -> Path:
  run_dir = Path(run_dir)
  if run_dir.exists() and not run_dir.is_dir():
    raise InputNotADirectory(f"{run_dir} is a file, not a run directory")
  if not run_dir.is_dir():
    raise InputFileNotFound(f"run directory not found: {run_dir}")
  out = out or run_dir / "report.md"
  base = out.parent
  evals = sorted(run_dir.rglob(RESULTS_FILE))
  sims = sorted(p for p in run_dir.rglob("*.json") if p.stem in SCENES)
  if not evals and not sims:
    raise FastStairInputError(
      f"{run_dir} holds no results.json (faststair eval) and no stairs15/tower.json "
      "(faststair sim2sim)"
    )
  output_file("--out", out)
  lines = [f"# FastStair report: {run_dir}", ""]
  pipeline = run_dir / PIPELINE_FILE
  if pipeline.is_file():
    p = PipelineSummary.read(pipeline)
    lines += [
      "## Training",
      "",
      f"Preset `{p.preset}`; iterations per stage: "
      + ", ".join(f"{s} {n}" for s, n in p.budgets.items())
      + ".",
      "",
    ]
  if evals:
    lines += ["## Evaluation (`faststair eval`)", ""]
    for path in evals:
      lines += _section_eval(EvalResults.read(path), path, base)
  if sims:
    lines += ["## Sim-to-sim (the task on MuJoCo C + ONNX Runtime)", ""]
    for path in sims:
      lines += _section_sim2sim(Sim2SimResult.read(path), path, base)
  out.write_text("\n".join(lines) + "\n")
  print(f"wrote {out}")
  return out
