"""What reaches the console: FastStair's own lines, not the libraries' chatter.

A smoke pipeline used to print ~1500 lines, nearly all of them the libraries': Warp's line per
loaded kernel module, mjlab's tables of every manager's terms at each env build, rsl_rl's two
networks and its ~40-line block per iteration, and a mujoco_warp warning per env build. The
CLI calls `quiet_libraries` once (the warnings); training keeps the rest behind ``--verbose``
(`quiet_warp`, `quiet_stdout`).
"""

from __future__ import annotations

import contextlib
import functools
import io
import warnings
from collections.abc import Callable, Iterator
from typing import TypeVar

LIBRARY_WARNINGS: tuple[tuple[type[Warning], str, str], ...] = (
  # The stair terrain is a height field and the G1's soles are capsules: at every env build
  # MuJoCo Warp says it makes at most one contact per such pair. Known (every FastStair run
  # trains so), and nothing a user can change.
  (UserWarning, r"mujoco_warp\.", r"MULTICCD is enabled, but the scene contains CCD pairs"),
)
"""(category, module regex, message regex) of the library warnings `quiet_libraries` hides;
FastStair's own warnings, and every other library warning, stay visible."""

F = TypeVar("F", bound=Callable)


def quiet_libraries() -> None:
  """Hide the library warnings a user cannot act on (`LIBRARY_WARNINGS`); cli.main calls it
  before a command runs."""
  for category, module, message in LIBRARY_WARNINGS:
    warnings.filterwarnings("ignore", message=message, category=category, module=module)


def quiet_warp() -> None:
  """Warp's info lines off (its banner, a line per loaded kernel module); its warnings stay.

  Warp 1.20 reads `config.log_level`; `config.quiet`, which mjlab sets from MJLAB_WARP_QUIET,
  no longer exists there; older Warp, which mjlab also allows, has only `quiet`."""
  import warp

  if hasattr(warp, "LOG_WARNING"):
    warp.config.log_level = warp.LOG_WARNING
  else:
    warp.config.quiet = True


KEPT_PREFIXES = ("[WARN", "[ERROR")
"""Lines that `quiet_stdout` still prints: mjlab's warnings (e.g. ``[WARNING] CUDA Graphs
disabled``, what a GPU user must see) and errors."""


class _WarningsOnly(io.TextIOBase):
  """A stdout that forwards only whole lines starting with `KEPT_PREFIXES`."""

  def __init__(self, out):
    self._out, self._line = out, ""

  def write(self, text: str) -> int:
    self._line += text
    *lines, self._line = self._line.split("\n")
    for line in lines:
      if line.lstrip().startswith(KEPT_PREFIXES):
        self._out.write(line + "\n")
    return len(text)

  def flush(self) -> None:
    self._out.flush()


@contextlib.contextmanager
def quiet_stdout(quiet: bool = True) -> Iterator[None]:
  """Drop what is printed to stdout inside the block (when `quiet`), except warning and error
  lines (`KEPT_PREFIXES`); stderr, Python warnings and exceptions still come through."""
  if not quiet:
    yield
    return
  import sys

  with contextlib.redirect_stdout(_WarningsOnly(sys.stdout)):
    yield


def silenced(fn: F) -> F:
  """`fn` with its stdout dropped (`quiet_stdout`)."""

  @functools.wraps(fn)
  def call(*args, **kwargs):
    with quiet_stdout():
      return fn(*args, **kwargs)

  return call  # type: ignore[return-value]
