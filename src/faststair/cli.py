"""The one FastStair command line: ``faststair COMMAND [SUBCOMMAND] [--options]``.

Each command is a kw_only dataclass whose fields are its options (parsed by tyro, with their
docstrings as help) and whose ``run()`` does the work.
"""

from __future__ import annotations

import faulthandler
import importlib
import os
import sys
import traceback

import tyro

from faststair.utils.console import quiet_libraries
from faststair.utils.errors import DiskFull, FastStairInputError, is_machine_refusal
from faststair.utils.lock import RunDirLocked
from faststair.utils.video import RendererUnavailable

COMMANDS: dict[str, str | dict[str, str]] = {
  "pipeline": "faststair.rl.pipeline:PipelineArgs",
  "train": {
    "pretrain": "faststair.rl.train:TrainPretrainArgs",
    "expert-low": "faststair.rl.train:TrainExpertLowArgs",
    "expert-high": "faststair.rl.train:TrainExpertHighArgs",
    "lora": "faststair.rl.train:TrainLoraArgs",
    "baseline": "faststair.rl.train:TrainBaselineArgs",
    "stage1-only": "faststair.rl.train:TrainStage1OnlyArgs",
    "amp": "faststair.rl.train:TrainAmpArgs",
  },
  "chunk": {
    "run": "faststair.rl.chunk:ChunkRunArgs",
    "commit": "faststair.rl.chunk:ChunkCommitArgs",
    "adopt": "faststair.rl.chunk:ChunkAdoptArgs",
    "card": "faststair.rl.chunk:ChunkCardArgs",
  },
  "export": "faststair.rl.export:ExportArgs",
  "sim2sim": "faststair.sim2sim.command:Sim2SimArgs",
  "eval": {
    "success": "faststair.eval.mjlab_eval:EvalSuccessArgs",
    "velocity": "faststair.eval.mjlab_eval:EvalVelocityArgs",
    "foothold": "faststair.eval.mjlab_eval:EvalFootholdArgs",
    "terminations": "faststair.eval.terminations:EvalTerminationsArgs",
  },
  "report": "faststair.eval.report:ReportArgs",
  "play": "faststair.viz.play:PlayArgs",
  "bench": {
    "planner": "faststair.bench.planner:BenchPlannerArgs",
    "env": "faststair.bench.env:BenchEnvArgs",
    "policy": "faststair.bench.policy:BenchPolicyArgs",
    "perception": "faststair.bench.perception:BenchPerceptionArgs",
    "learning": "faststair.bench.learning:BenchLearningArgs",
    "walk": "faststair.bench.walk:BenchWalkArgs",
  },
  "plot": {
    "planner": "faststair.viz.planner:PlotPlannerArgs",
    "episode": "faststair.viz.episode:PlotEpisodeArgs",
    "perception": "faststair.viz.perception:PlotPerceptionArgs",
  },
}
"""Command name -> its args dataclass as ``"module:Class"``, or a group: sub-command name ->
that. Named, not imported: a command imports its own module only (`command_class`), so
``faststair train pretrain --help`` does not wait for the other commands' imports, and
one module's slow import slows only its own command. (The args modules themselves import
torch, mjlab and matplotlib only where they run; tests/test_cli_fast.py holds both.)"""


USER_ERRORS = (FastStairInputError, DiskFull, RunDirLocked, RendererUnavailable)
"""What `main` prints as one ``faststair X: error: ...`` line: failures the user fixes (the
input, the disk, another training in the run directory, a missing OpenGL). Any other exception
is a bug and prints its traceback."""


def command_class(target: str) -> type:
  """The args dataclass that a `COMMANDS` entry names."""
  module, _, name = target.partition(":")
  return getattr(importlib.import_module(module), name)


def _usage() -> str:
  lines = [
    "usage: faststair COMMAND [SUBCOMMAND] [--options]   (--help after it for its options)",
    "",
  ]
  for name, entry in COMMANDS.items():
    for sub, target in entry.items() if isinstance(entry, dict) else [("", entry)]:
      doc = (command_class(target).__doc__ or "").strip().splitlines()[0]
      lines.append(f"  faststair {(name + ' ' + sub).strip():<20} {doc}")
  return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
  # A crash in native code (MuJoCo, Warp, torch) kills the process without a Python exception:
  # faulthandler prints every thread's Python stack to stderr first, the traceback a fix needs.
  # The process's own stderr (file descriptor 2), also where sys.stderr was replaced by an
  # object without one (a caller's captured stream).
  if sys.__stderr__ is not None:
    faulthandler.enable(file=sys.__stderr__)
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
  quiet_libraries()
  try:
    args = tyro.cli(command_class(entry), args=argv, prog=prog)
    args.run()
  except Exception as e:
    if not (isinstance(e, USER_ERRORS) or is_machine_refusal(e)):
      # Anything else is a bug in FastStair, however it is spelled (a plain ValueError from a
      # zip(strict=True) included): its traceback is what a fix needs. KeyboardInterrupt and
      # SystemExit are not Exceptions and pass through.
      traceback.print_exc()
      raise SystemExit(
        f"{prog}: internal error: this is a bug in FastStair, not in your input; please report "
        "it with the traceback above"
      ) from None
    # The user's to fix (a wrong checkpoint, a missing or misplaced file, an unknown robot, a
    # full disk or a refused write, no OpenGL for a --video): the message names it, a
    # traceback would bury it. FASTSTAIR_DEBUG=1 shows the traceback instead.
    if os.environ.get("FASTSTAIR_DEBUG"):
      raise
    raise SystemExit(f"{prog}: error: {e}\n(FASTSTAIR_DEBUG=1 shows the traceback)") from None


if __name__ == "__main__":
  main()
