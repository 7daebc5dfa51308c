"""Checks of user input made before any work starts: each error names the option and value."""

from __future__ import annotations

import math
import os
from pathlib import Path

from faststair.utils.errors import (
  FastStairInputError,
  InputIsADirectory,
  InputNotADirectory,
  InputNotWritable,
)


def require_range(
  option: str,
  value: float,
  lo: float | None = None,
  hi: float | None = None,
  *,
  lo_open: bool = False,
  unit: str = "",
) -> float:
  """`value` finite and within [lo, hi] ((lo, hi] with `lo_open`), else a `FastStairInputError`
  that names `option`; returns it."""
  v = float(value)
  ok = math.isfinite(v)
  ok = ok and (lo is None or (v > lo if lo_open else v >= lo)) and (hi is None or v <= hi)
  if not ok:
    # (Each bound formatted on its own: a format spec after the conditional would apply to
    # the 'inf' string too.)
    bounds = f"{'(' if lo_open else '['}{'-inf' if lo is None else format(lo, 'g')}, "
    bounds += f"{'inf' if hi is None else format(hi, 'g')}]"
    raise FastStairInputError(f"{option} {value!r} is outside {bounds}{' ' + unit if unit else ''}")
  return v


def warn_outside(option: str, value: float, band: tuple[float, float], what: str) -> bool:
  """One warning line when `value` is legal but outside `band` (what the policy was trained
  on); returns whether it warned."""
  lo, hi = band
  if lo <= value <= hi:
    return False
  print(f"[faststair] warning: {option} {value:g} is outside {what} [{lo:g}, {hi:g}]", flush=True)
  return True


def require_dir_path(option: str, path: Path) -> Path:
  """`path` can be (or become) a directory: neither it nor a parent is a file. Touches nothing."""
  path = Path(path)
  for p in (path, *path.parents):
    if p.exists() and not p.is_dir():
      raise InputNotADirectory(f"{option} {path}: {p} is a file, not a directory")
  return path


def output_dir(option: str, path: Path) -> Path:
  """`path` usable as an output directory (created): not a file, writable."""
  path = require_dir_path(option, path)
  try:
    path.mkdir(parents=True, exist_ok=True)
  except PermissionError:
    raise InputNotWritable(f"{option} {path}: cannot create it (permission denied)") from None
  if not os.access(path, os.W_OK):
    raise InputNotWritable(f"{option} {path}: not writable")
  return path


def output_file(option: str, path: Path) -> Path:
  """`path` usable as an output file: not a directory, in a writable directory (created)."""
  path = Path(path)
  if path.is_dir():
    raise InputIsADirectory(f"{option} {path} is a directory; give a file name")
  output_dir(option, path.parent)
  return path
