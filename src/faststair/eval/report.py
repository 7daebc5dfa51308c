"""`faststair report RUN_DIR`: one Markdown page from a run's evaluation and sim-to-sim results.

It reads every ``RUN_DIR/**/results.json`` written by `faststair eval` and every
``RUN_DIR/**/{stairs15,tower}.json`` written by `faststair sim2sim`, and writes
``RUN_DIR/report.md``: a table like the paper's per experiment, the figures beside them and the
exact command that made each.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import tyro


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


def _foothold_cell(r: dict) -> str:
  late = r.get("late_touchdowns")  # absent in results written before late landings counted
  late_ = "" if late is None else f", {late} late"
  return f"{_fmt(r['mean_m'])} ({r['touchdowns']}{late_})"


def _section_eval(res: dict, path: Path, base: Path) -> list[str]:
  a, pol = res["args"], res["policies"]
  fig = os.path.relpath(path.parent / f"{res['eval']}.png", base)
  lines = []
  if res["eval"] == "success":
    speeds = [k for k in next(iter(pol.values())) if k not in ("checkpoint", "perception")]
    lines += [
      f"### Traversal success, {100 * a['step_height']:.0f} cm stairs ({a['direction']}), "
      f"{a['num_robots']} robots, {a['duration']:g} s",
      "",
      "| policy | " + " | ".join(f"{s} m/s" for s in speeds) + " |",
      "|---|" + "---|" * len(speeds),
    ]
    for name, r in pol.items():
      lines.append(
        f"| {name} | " + " | ".join(_fmt(r[s]["success_ratio"], pct=True) for s in speeds) + " |"
      )
  elif res["eval"] == "velocity":
    lines += [
      f"### Velocity tracking, v_x ~ U{tuple(a['vx_range'])} every {a['resample_s']:g} s, "
      f"{100 * a['step_height']:.0f} cm stairs",
      "",
      "| policy | median MAE [m/s] | trials |",
      "|---|---|---|",
    ]
    for name, r in pol.items():
      lines.append(f"| {name} | {_fmt(r['median_mae'])} | {len(r['mae'])} |")
  else:
    speeds = [k for k in next(iter(pol.values())) if k not in ("checkpoint", "perception")]
    lines += [
      "### Foothold tracking (mean planar error [m])",
      "",
      "Every touchdown against the target planned for its swing; in brackets the touchdowns and,",
      "of them, the late ones (landed after the gait clock had switched feet).",
      "",
      "| policy | " + " | ".join(f"{s} m/s" for s in speeds) + " |",
      "|---|" + "---|" * len(speeds),
    ]
    for name, r in pol.items():
      lines.append(f"| {name} | " + " | ".join(_foothold_cell(r[s]) for s in speeds) + " |")
  lines += ["", f"![{res['eval']}]({fig})", ""]
  if res.get("command"):
    lines += ["```bash", res["command"], "```", ""]
  return lines


def _section_sim2sim(res: dict, path: Path, base: Path) -> list[str]:
  fig = os.path.relpath(path.with_suffix(".png"), base)
  rows = [
    ("control rate", f"{res['control_rate_hz']:.0f} Hz"),
    ("real-time factor", f"{res['real_time_factor']:.2f}"),
    ("deadline misses", str(res["deadline_misses"])),
    (
      "compute per control step",
      f"{res['compute_ms_mean']:.2f} ms (max {res['compute_ms_max']:.2f})",
    ),
    ("peak forward speed", f"{res['peak_speed_mps']:.2f} m/s"),
    ("fell", f"at {res['fell_at_s']:.2f} s" if res["fell"] else "no"),
  ]
  if res["scene"] == "tower":
    title = f"### Tower: {res['steps']} steps x {100 * res['rise_m']:.0f} cm (the paper: 12 s)"
    top = f"yes, in {res['time_to_top_s']:.1f} s" if res["reached_top"] else "no"
    rows.insert(0, ("reached the top", top))
  else:
    title = f"### MuJoCo sim-to-sim, {100 * res['rise_m']:.0f} cm stairs, 0 -> 1.6 -> 0 m/s"
    rows.insert(0, ("passed ascent and descent", "yes" if res["passed_descent"] else "no"))
  lines = [
    title,
    "",
    "| | |",
    "|---|---|",
    *(f"| {k} | {v} |" for k, v in rows),
    "",
    f"![{res['scene']}]({fig})",
    "",
  ]
  if res.get("command"):
    lines += ["```bash", res["command"], "```", ""]
  return lines


def write_report(run_dir: Path, out: Path | None = None) -> Path:
  run_dir = Path(run_dir)
  if not run_dir.is_dir():
    raise FileNotFoundError(f"run directory not found: {run_dir}")
  out = out or run_dir / "report.md"
  base = out.parent
  evals = sorted(run_dir.rglob("results.json"))
  sims = sorted(p for p in run_dir.rglob("*.json") if p.stem in ("stairs15", "tower"))
  if not evals and not sims:
    raise ValueError(
      f"{run_dir} holds no results.json (faststair eval) and no stairs15/tower.json "
      "(faststair sim2sim)"
    )
  lines = [f"# FastStair report: {run_dir}", ""]
  pipeline = run_dir / "pipeline.json"
  if pipeline.is_file():
    p = json.loads(pipeline.read_text())
    lines += [
      "## Training",
      "",
      f"Preset `{p['preset']}`; iterations per stage: "
      + ", ".join(f"{s} {n}" for s, n in p["budgets"].items())
      + ".",
      "",
    ]
  if evals:
    lines += ["## Evaluation in the training simulator (mjlab)", ""]
    for path in evals:
      lines += _section_eval(json.loads(path.read_text()), path, base)
  if sims:
    lines += ["## Sim-to-sim (plain MuJoCo + ONNX Runtime)", ""]
    for path in sims:
      lines += _section_sim2sim(json.loads(path.read_text()), path, base)
  out.write_text("\n".join(lines) + "\n")
  print(f"wrote {out}")
  return out
