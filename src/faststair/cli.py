"""The one FastStair command line: ``faststair <group> <command> [--options]``.

Each command is a kw_only dataclass whose fields are its options (parsed by tyro, with their
docstrings as help) and whose ``run()`` does the work.
"""

from __future__ import annotations

import sys

import tyro

from faststair.bench.env import BenchEnvArgs
from faststair.bench.planner import BenchPlannerArgs
from faststair.rl.train import TrainPretrainArgs
from faststair.viz.episode import PlotEpisodeArgs
from faststair.viz.planner import PlotPlannerArgs

COMMANDS: dict[str, dict[str, type]] = {
  "train": {"pretrain": TrainPretrainArgs},
  "bench": {"planner": BenchPlannerArgs, "env": BenchEnvArgs},
  "plot": {"planner": PlotPlannerArgs, "episode": PlotEpisodeArgs},
}


def _usage() -> str:
  lines = [
    "usage: faststair <group> <command> [--options]   (--help after a command for its options)",
    "",
  ]
  for group, cmds in COMMANDS.items():
    for name, cls in cmds.items():
      doc = (cls.__doc__ or "").strip().splitlines()[0]
      lines.append(f"  faststair {group + ' ' + name:<17} {doc}")
  return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
  argv = list(sys.argv[1:] if argv is None else argv)
  if not argv or argv[0] in ("-h", "--help"):
    print(_usage())
    return
  group = argv.pop(0)
  if group not in COMMANDS:
    raise SystemExit(
      f"faststair: unknown command group {group!r}; choose from {sorted(COMMANDS)}\n\n{_usage()}"
    )
  if not argv or argv[0] in ("-h", "--help"):
    print(_usage())
    return
  name = argv.pop(0)
  if name not in COMMANDS[group]:
    raise SystemExit(
      f"faststair {group}: unknown command {name!r}; "
      f"choose from {sorted(COMMANDS[group])}\n\n{_usage()}"
    )
  args = tyro.cli(COMMANDS[group][name], args=argv, prog=f"faststair {group} {name}")
  args.run()


if __name__ == "__main__":
  main()
