"""Wall-time budgets that count from the process's start."""

from __future__ import annotations

import os
import time
from pathlib import Path


def process_started_monotonic() -> float:
  """``time.monotonic()`` at this process's start, so a budget includes Python's start and the
  imports (seconds on a fresh GPU machine). Linux's /proc; elsewhere: now."""
  try:
    # /proc/self/stat field 22 (index 19 after the ")" closing the command name): the start
    # time in clock ticks since boot; /proc/uptime: seconds since boot.
    ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
    uptime = float(Path("/proc/uptime").read_text().split()[0])
    age = uptime - ticks / os.sysconf("SC_CLK_TCK")
  except (OSError, ValueError, IndexError):
    return time.monotonic()
  return time.monotonic() - max(age, 0.0)
