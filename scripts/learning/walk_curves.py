"""Training curves of the walking protocol's arms against env steps, from their progress.csv.

Four panels (return, mean episode length, the time-out share of the episodes that ended,
action std), one line per arm, each smoothed over a window of iterations; an arm that resumed
another (`--resume`) shows its whole run, the rows of the committed run first.

  python scripts/learning/walk_curves.py OUT.png NAME=STAGE_DIR [NAME=STAGE_DIR ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from faststair.rl.progress import read_progress  # noqa: E402

PANELS = (
  ("mean_reward", "return (task reward, per episode)"),
  ("mean_episode_s", "episode length [s]"),
  ("time_out_ratio", "time-outs / episodes ended"),
  ("action_std", "action std"),
)


def smooth(values: np.ndarray, window: int) -> np.ndarray:
  """Trailing mean over `window` rows (NaNs skipped)."""
  out = np.empty_like(values)
  for i in range(len(values)):
    chunk = values[max(0, i - window + 1) : i + 1]
    out[i] = np.nanmean(chunk) if np.isfinite(chunk).any() else np.nan
  return out


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument("out", type=Path)
  parser.add_argument("arms", nargs="+", help="NAME=STAGE_DIR")
  parser.add_argument("--window", type=int, default=20, help="iterations per smoothing window")
  args = parser.parse_args()
  fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
  for spec in args.arms:
    name, _, stage_dir = spec.partition("=")
    rows = read_progress(Path(stage_dir) / "progress.csv")
    steps = np.array([r.env_steps for r in rows], float) / 1e6
    for ax, (key, label) in zip(axes.flat, PANELS, strict=True):
      raw = np.array([getattr(r, key) if getattr(r, key) is not None else np.nan for r in rows])
      ax.plot(steps, smooth(raw.astype(float), args.window), label=name, lw=1.2)
      ax.set_title(label, fontsize=10)
      ax.grid(alpha=0.3)
  for ax in axes[1]:
    ax.set_xlabel("env steps [M]")
  axes[0][0].legend(fontsize=8)
  fig.suptitle("Walking protocol arms (G1, stage 1, CPU engine, 512 envs)", fontsize=11)
  fig.tight_layout()
  fig.savefig(args.out, dpi=110)
  print(f"wrote {args.out}")


if __name__ == "__main__":
  main()
