"""Compare the arms of `ppo_sweep.sh` at equal env steps (docs/learning.md).

Every arm resumes the same committed checkpoint; the window is the last quarter of the env
steps that every arm reached, so a longer rollout (more samples per iteration) is compared at
the same samples, not the same iterations. Samples/s are whole iterations (collection plus
update, rsl_rl's timers), the median after the first three.

  python scripts/learning/compare_arms.py OUT ARM [ARM ...] [--json FILE]
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

METRICS = {
  "return": "Train/mean_reward",
  "episode_steps": "Train/mean_episode_length",
  "feet_peak_height_m": "Metrics/peak_height_mean",
  "vel_error_xy": "Metrics/twist/error_vel_xy",
  "foot_to_reference_m": "Metrics/foothold/foot_to_reference_m",
  "r_track_linear_velocity": "Episode_Reward/track_linear_velocity",
  "r_foothold": "Episode_Reward/foothold",
  "r_gait_contact": "Episode_Reward/gait_contact",
  "fell_over": "Episode_Termination/fell_over",
  "time_out": "Episode_Termination/time_out",
  "learning_rate": "Loss/learning_rate",
  "action_std": "Policy/mean_std",
  "collection_s": "Perf/collection_time",
  "learning_s": "Perf/learning_time",
}


def read_arm(out: Path, arm: str) -> tuple[dict[int, int], dict[str, dict[int, float]]]:
  """(iteration -> env steps since the resumed checkpoint, metric -> iteration -> value)."""
  rows = list(csv.DictReader((out / arm / "progress.csv").open()))
  (events,) = (out / f"{arm}_work" / "run" / "pretrain").glob("events.out.tfevents.*")
  acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
  acc.Reload()
  tags = set(acc.Tags()["scalars"])
  series = {k: {e.step: e.value for e in acc.Scalars(t)} for k, t in METRICS.items() if t in tags}
  first = min(series["collection_s"])  # this chunk's first iteration
  rows = [r for r in rows if int(r["iteration"]) >= first]
  per_it = int(rows[1]["env_steps"]) - int(rows[0]["env_steps"])
  start = int(rows[0]["env_steps"]) - per_it
  return {int(r["iteration"]): int(r["env_steps"]) - start for r in rows}, series


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument("out", type=Path)
  parser.add_argument("arms", nargs="+")
  parser.add_argument("--json", type=Path, default=None)
  a = parser.parse_args()
  arms = {arm: read_arm(a.out, arm) for arm in a.arms}
  common = min(max(steps.values()) for steps, _ in arms.values())
  lo = 0.75 * common
  result = {"window_env_steps": [lo, common], "arms": {}}
  print(f"window: env steps {lo:,.0f} to {common:,} after the resumed checkpoint")
  cols = ["iterations", "samples_per_s", *METRICS]
  print("| arm | " + " | ".join(cols) + " |")
  for arm, (steps, series) in arms.items():
    its = sorted(steps)
    window = [i for i in its if lo < steps[i] <= common]
    per_it = steps[its[1]] - steps[its[0]]
    times = [series["collection_s"][i] + series["learning_s"][i] for i in its[3:]]
    row = {"iterations": len(its), "samples_per_s": per_it / statistics.median(times)}
    for key, values in series.items():
      picked = [values[i] for i in window if i in values]
      row[key] = statistics.mean(picked) if picked else None
    result["arms"][arm] = row
    cells = [
      f"{row[c]:.4g}" if isinstance(row.get(c), float) else str(row.get(c, "")) for c in cols
    ]
    print(f"| {arm} | " + " | ".join(cells) + " |")
  if a.json is not None:
    a.json.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
  main()
