"""Atomic file writes."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from faststair.utils.errors import DiskFull


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
  """Yield a temporary path beside `path`; on success rename it onto `path` (atomic on POSIX).

  On an exception the temporary file is removed and `path` keeps its previous content.
  """
  path.parent.mkdir(parents=True, exist_ok=True)
  fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
  os.close(fd)
  try:
    yield Path(tmp)
    # Data on disk before the rename, and the rename itself after: a power cut can then leave
    # the old file or the new one, never a renamed empty one.
    try:
      with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    except OSError as e:  # ENOSPC surfaces here on some filesystems (NFS): name the file
      full = e.errno in (errno.ENOSPC, errno.EDQUOT)
      raise (DiskFull if full else OSError)(e.errno, f"{e.strerror} writing {path}") from None
    os.replace(tmp, path)
    # Some network and FUSE filesystems refuse a directory fsync (EINVAL) after a good write.
    with contextlib.suppress(OSError):
      dir_fd = os.open(path.parent, os.O_RDONLY)
      try:
        os.fsync(dir_fd)
      finally:
        os.close(dir_fd)
  except BaseException:
    with contextlib.suppress(FileNotFoundError):
      os.unlink(tmp)
    raise


def write_json_atomic(path: Path, data: dict) -> None:
  with atomic_path(path) as tmp:
    tmp.write_text(json.dumps(data, indent=2) + "\n")
