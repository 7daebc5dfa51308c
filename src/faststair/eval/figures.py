"""Figures in the style of the paper's: bars for success, box plots for MAE, bars for footholds."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:
  from faststair.eval.results import EvalResults


def _grouped_bars(
  results: EvalResults, key: str, scale: float, ylabel: str, title: str, out: Path
) -> None:
  """One bar per policy and speed: `scale` times the speed's `key` (a field of its numbers)."""
  from faststair.eval.results import speed_key

  policies = results.policies
  speeds = results.speeds()
  width = 0.8 / len(policies)
  fig, ax = plt.subplots(figsize=(7, 4))
  for n, (name, res) in enumerate(policies.items()):
    vals = [scale * getattr(res.by_speed[s], key) for s in speeds]
    bars = ax.bar(
      np.arange(len(speeds)) + (n - (len(policies) - 1) / 2) * width, vals, width, label=name
    )
    ax.bar_label(bars, fmt="%.0f" if scale == 100 else "%.3f", fontsize=7)
  ax.set_xticks(np.arange(len(speeds)), [f"{speed_key(s)} m/s" for s in speeds])
  ax.set_ylabel(ylabel)
  ax.set_title(title)
  ax.legend(fontsize=8)
  fig.tight_layout()
  fig.savefig(out, dpi=110)
  plt.close(fig)


def plot_success(results: EvalResults, out: Path) -> None:
  setup = results.setup
  _grouped_bars(
    results,
    "success_ratio",
    100.0,
    "success ratio [%]",
    f"Traversal success, {100 * setup.step_height:.0f} cm stairs "
    f"({results.experiment.direction}), {setup.num_robots} robots",
    out,
  )


def plot_foothold(results: EvalResults, out: Path) -> None:
  _grouped_bars(results, "mean_m", 1.0, "mean planar foothold error [m]", "Foothold tracking", out)


def velocity_title(results: EvalResults) -> str:
  """``Velocity tracking, v_x ~ U(0.3, 1.0) every 3 s, flat ground``."""
  velocity = results.experiment
  return (
    f"Velocity tracking, v_x ~ U{velocity.vx_range} every {velocity.resample_s:g} s, "
    f"{velocity.ground(results.setup)}"
  )


def plot_velocity(results: EvalResults, out: Path) -> None:
  policies = results.experiment.policies
  fig, ax = plt.subplots(figsize=(7, 4))
  ax.boxplot([res.mae for res in policies.values()], tick_labels=list(policies), showfliers=True)
  ax.set_ylabel("velocity-tracking MAE [m/s]")
  ax.set_title(velocity_title(results))
  fig.tight_layout()
  fig.savefig(out, dpi=110)
  plt.close(fig)
