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

from faststair.utils.errors import FastStairInputError

LOCK_FILE = ".lock"


class RunDirLocked(RuntimeError):
  """Another live process trains into this directory."""


@contextlib.contextmanager
def run_dir_lock(directory: Path) -> Iterator[Path]:
  """Hold the exclusive lock of `directory` (created if needed) inside the block."""
  from faststair.utils.checks import output_dir

  directory = output_dir("--run-dir", directory)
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
    except OSError as e:
      # The run directory's filesystem is the user's choice (--run-dir): not a bug.
      raise FastStairInputError(
        f"cannot lock {path}: {e.strerror} (NFS without locks?); choose another --run-dir"
      ) from None
    os.ftruncate(fd, 0)
    since = time.strftime("%Y-%m-%dT%H:%M:%S")
    os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since {since}\n".encode(), 0)
    yield path
  finally:
    os.close(fd)  # closing the descriptor releases the flock
