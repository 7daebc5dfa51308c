"""Atomic writes keep the old file on failure and leave no temporaries."""

import errno
import os

import pytest

from faststair.utils.errors import DiskFull
from faststair.utils.io import atomic_path


def test_atomic_path_replaces_on_success_and_keeps_old_on_failure(tmp_path):
  target = tmp_path / "model.pt"
  target.write_text("old")
  with pytest.raises(RuntimeError), atomic_path(target) as tmp:
    tmp.write_text("half-written")
    raise RuntimeError("interrupted")
  assert target.read_text() == "old"
  with atomic_path(target) as tmp:
    tmp.write_text("new")
  assert target.read_text() == "new"
  assert [p.name for p in tmp_path.iterdir()] == ["model.pt"]


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EIO], ids=["ENOSPC", "EIO"])
def test_a_failed_flush_names_the_file_and_a_full_disk_is_disk_full(tmp_path, monkeypatch, code):
  """A full disk is the user's to fix (`DiskFull`: one line from the CLI); another I/O error
  stays a plain OSError. Either way the old file is kept and no temporary is left."""
  target = tmp_path / "model.pt"
  target.write_text("old")

  def fsync(fd):
    raise OSError(code, os.strerror(code))

  monkeypatch.setattr(os, "fsync", fsync)
  with pytest.raises(OSError, match=f"{os.strerror(code)} writing .*model.pt") as e:
    with atomic_path(target) as tmp:
      tmp.write_text("new")
  assert e.value.errno == code
  assert isinstance(e.value, DiskFull) == (code == errno.ENOSPC)
  assert target.read_text() == "old"
  assert [p.name for p in tmp_path.iterdir()] == ["model.pt"]
