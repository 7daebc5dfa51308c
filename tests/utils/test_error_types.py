"""The user's failures as types: what they are caught as, and what they print."""

import errno
import pickle

import pytest

from faststair.utils.errors import (
  DiskFull,
  FastStairInputError,
  InputFileNotFound,
  InputIsADirectory,
  InputNotADirectory,
  InputNotWritable,
)

PATH_ERRORS = [
  (InputFileNotFound, FileNotFoundError),
  (InputNotADirectory, NotADirectoryError),
  (InputIsADirectory, IsADirectoryError),
  (InputNotWritable, PermissionError),
]


@pytest.mark.parametrize(("cls", "os_error"), PATH_ERRORS, ids=[c.__name__ for c, _ in PATH_ERRORS])
def test_a_path_error_is_an_input_error_and_its_os_error(cls, os_error):
  """Caught as either (``except FileNotFoundError`` in library code, the CLI's input errors),
  and its one argument is all it prints (no ``[Errno ...]``); a worker process's copy
  (pickled back, as torchrunx does) is the same."""
  msg = "--run-dir runs/x: runs/x is a file, not a directory"
  for e in (cls(msg), pickle.loads(pickle.dumps(cls(msg)))):
    assert type(e) is cls
    assert isinstance(e, FastStairInputError) and isinstance(e, ValueError)
    assert isinstance(e, os_error)
    assert str(e) == msg and e.args == (msg,)
    with pytest.raises(os_error, match="is a file, not a directory"):
      raise e


def test_disk_full_is_an_os_error_with_its_errno():
  e = DiskFull(errno.ENOSPC, "no space left on device writing runs/x/model_3.pt")
  assert isinstance(e, OSError) and not isinstance(e, ValueError)
  assert e.errno == errno.ENOSPC
  assert str(e) == "[Errno 28] no space left on device writing runs/x/model_3.pt"
  assert pickle.loads(pickle.dumps(e)).errno == errno.ENOSPC
