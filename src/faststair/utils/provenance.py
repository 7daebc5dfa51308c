"""Where a result came from: the command line that made it, recorded in its JSON."""

from __future__ import annotations

import shlex
import sys


def command_line() -> str:
  """The ``faststair ...`` command this process runs, or "" when it is not the CLI (a test, a
  notebook): the results then say nothing rather than something untrue."""
  return shlex.join(["faststair", *sys.argv[1:]]) if sys.argv and "faststair" in sys.argv[0] else ""
