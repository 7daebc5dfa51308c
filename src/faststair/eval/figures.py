"""Figures in the style of the paper's: bars for success, box plots for MAE, bars for footholds."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _grouped_bars(
  results: dict, key: str, scale: float, ylabel: str, title: str, out: Path
) -> None:
  policies = results["policies"]
  speeds = [k for k in next(iter(policies.values())) if k not in ("checkpoint", "perception")]
  width = 0.8 / len(policies)
  fig, ax = plt.subplots(figsize=(7, 4))
  for n, (name, res) in enumerate(policies.items()):
    vals = [scale * res[s][key] for s in speeds]
    bars = ax.bar(
      np.arange(len(speeds)) + (n - (len(policies) - 1) / 2) * width, vals, width, label=name
    )
    ax.bar_label(bars, fmt="%.0f" if scale == 100 else "%.3f", fontsize=7)
  ax.set_xticks(np.arange(len(speeds)), [f"{s} m/s" for s in speeds])
  ax.set_ylabel(ylabel)
  ax.set_title(title)
  ax.legend(fontsize=8)
  fig.tight_layout()
  fig.savefig(out, dpi=110)
  plt.close(fig)


def plot_success(results: dict, out: Path) -> None:
  a = results["args"]
  _grouped_bars(
    results,
    "success_ratio",
    100.0,
    "success ratio [%]",
    f"Traversal success, {100 * a['step_height']:.0f} cm stairs ({a['direction']}), "
    f"{a['num_robots']} robots",
    out,
  )


def plot_foothold(results: dict, out: Path) -> None:
  _grouped_bars(results, "mean_m", 1.0, "mean planar foothold error [m]", "Foothold tracking", out)


def plot_velocity(results: dict, out: Path) -> None:
  a = results["args"]
  policies = results["policies"]
  fig, ax = plt.subplots(figsize=(7, 4))
  ax.boxplot([res["mae"] for res in policies.values()], tick_labels=list(policies), showfliers=True)
  ax.set_ylabel("velocity-tracking MAE [m/s]")
  ax.set_title(
    f"Velocity tracking, v_x ~ U{tuple(a['vx_range'])} every {a['resample_s']:g} s, "
    f"{100 * a['step_height']:.0f} cm stairs"
  )
  fig.tight_layout()
  fig.savefig(out, dpi=110)
  plt.close(fig)
