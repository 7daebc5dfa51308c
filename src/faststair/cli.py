"""The one FastStair command line: ``faststair COMMAND [SUBCOMMAND] [--options]``.

Each command is a kw_only dataclass whose fields are its options (parsed by tyro, with their
docstrings as help) and whose ``run()`` does the work.
"""

from __future__ import annotations

import os
import sys

import tyro

from faststair.bench.env import BenchEnvArgs
from faststair.bench.learning import BenchLearningArgs
from faststair.bench.perception import BenchPerceptionArgs
from faststair.bench.planner import BenchPlannerArgs
from faststair.bench.policy import BenchPolicyArgs
from faststair.eval.mjlab_eval import EvalFootholdArgs, EvalSuccessArgs, EvalVelocityArgs
from faststair.eval.report import ReportArgs
from faststair.rl.chunk import ChunkCommitArgs, ChunkRunArgs
from faststair.rl.export import ExportArgs
from faststair.rl.pipeline import PipelineArgs
from faststair.rl.train import (
  TrainBaselineArgs,
  TrainExpertHighArgs,
  TrainExpertLowArgs,
  TrainLoraArgs,
  TrainPretrainArgs,
  TrainPretrainedArgs,
)
from faststair.sim2sim.runner import Sim2SimArgs
from faststair.utils.lock import RunDirLocked
from faststair.viz.episode import PlotEpisodeArgs
from faststair.viz.perception import PlotPerceptionArgs
from faststair.viz.planner import PlotPlannerArgs

COMMANDS: dict[str, type | dict[str, type]] = {
  "pipeline": PipelineArgs,
  "train": {
    "pretrain": TrainPretrainArgs,
    "expert-low": TrainExpertLowArgs,
    "expert-high": TrainExpertHighArgs,
    "lora": TrainLoraArgs,
    "baseline": TrainBaselineArgs,
    "pretrained": TrainPretrainedArgs,
  },
  "chunk": {"run": ChunkRunArgs, "commit": ChunkCommitArgs},
  "export": ExportArgs,
  "sim2sim": Sim2SimArgs,
  "eval": {"success": EvalSuccessArgs, "velocity": EvalVelocityArgs, "foothold": EvalFootholdArgs},
  "report": ReportArgs,
  "bench": {
    "planner": BenchPlannerArgs,
    "env": BenchEnvArgs,
    "policy": BenchPolicyArgs,
    "perception": BenchPerceptionArgs,
    "learning": BenchLearningArgs,
  },
  "plot": {
    "planner": PlotPlannerArgs,
    "episode": PlotEpisodeArgs,
    "perception": PlotPerceptionArgs,
  },
}
"""Command name -> its args dataclass, or a group: sub-command name -> args dataclass."""


def _usage() -> str:
  lines = [
    "usage: faststair COMMAND [SUBCOMMAND] [--options]   (--help after it for its options)",
    "",
  ]
  for name, entry in COMMANDS.items():
    for sub, cls in entry.items() if isinstance(entry, dict) else [("", entry)]:
      doc = (cls.__doc__ or "").strip().splitlines()[0]
      lines.append(f"  faststair {(name + ' ' + sub).strip():<20} {doc}")
  return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
  argv = list(sys.argv[1:] if argv is None else argv)
  if not argv or argv[0] in ("-h", "--help"):
    print(_usage())
    return
  name = argv.pop(0)
  if name not in COMMANDS:
    raise SystemExit(
      f"faststair: unknown command {name!r}; choose from {sorted(COMMANDS)}\n\n{_usage()}"
    )
  entry, prog = COMMANDS[name], f"faststair {name}"
  if isinstance(entry, dict):
    if not argv or argv[0] in ("-h", "--help"):
      print(_usage())
      return
    sub = argv.pop(0)
    if sub not in entry:
      raise SystemExit(
        f"faststair {name}: unknown command {sub!r}; choose from {sorted(entry)}\n\n{_usage()}"
      )
    entry, prog = entry[sub], f"{prog} {sub}"
  args = tyro.cli(entry, args=argv, prog=prog)
  try:
    args.run()
  except (ValueError, OSError, RunDirLocked) as e:
    # Bad input (a wrong checkpoint, a missing or misplaced file, an unknown robot, a full
    # disk): the message names it.
    # FASTSTAIR_DEBUG=1 shows the traceback instead.
    if os.environ.get("FASTSTAIR_DEBUG"):
      raise
    raise SystemExit(f"{prog}: error: {e}\n(FASTSTAIR_DEBUG=1 shows the traceback)") from None


if __name__ == "__main__":
  main()
