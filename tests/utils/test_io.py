"""Atomic writes keep the old file on failure and leave no temporaries."""

import pytest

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
