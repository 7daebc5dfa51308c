"""One writer per run directory: an exclusive ``flock`` on ``DIR/.lock`` for a training's life.

The kernel releases a flock when its process dies (kill -9 included), so a lock left by a dead
process is simply taken over; the file's text (pid, host, start) only says who holds it.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

LOCK_FILE = ".lock"


class RunDirLocked(RuntimeError):
  """Another live process trains into this directory."""


@contextlib.contextmanager
def run_dir_lock(directory: Path) -> Iterator[Path]:
  """Hold the exclusive lock of `directory` (created if needed) inside the block."""
  directory = Path(directory)
  for parent in (directory, *directory.parents):
    if parent.exists() and not parent.is_dir():
      raise NotADirectoryError(f"run directory {directory}: {parent} is a file")
  try:
    directory.mkdir(parents=True, exist_ok=True)
  except PermissionError:
    raise PermissionError(
      f"run directory {directory} cannot be created: permission denied"
    ) from None
  if not os.access(directory, os.W_OK):
    raise PermissionError(f"run directory {directory} is not writable")
  path = directory / LOCK_FILE
  fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
  try:
    try:
      fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
      holder = os.pread(fd, 512, 0).decode(errors="replace").strip() or "an unknown process"
      raise RunDirLocked(
        f"{directory} is being trained into by {holder}; wait for it, stop it, or choose "
        "another --run-dir"
      ) from None
    os.ftruncate(fd, 0)
    since = time.strftime("%Y-%m-%dT%H:%M:%S")
    os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since {since}\n".encode(), 0)
    yield path
  finally:
    os.close(fd)  # closing the descriptor releases the flock
