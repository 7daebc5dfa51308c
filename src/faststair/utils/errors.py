"""The failures that are the user's to fix, as opposed to bugs in FastStair.

`faststair` (src/faststair/cli.py) prints these as one line, the message, since the message
names the option, file or value to change. Every other exception that escapes a command is a
bug and keeps its traceback. Library code raises these for input only: an invariant that only a
bug can break stays a plain `ValueError`/`RuntimeError`/`AssertionError`.

The path errors also subclass the matching `OSError`, so ``except FileNotFoundError`` (and
``pytest.raises(NotADirectoryError)``) still see them; raise them with one message argument
(``str()`` is then the message, with no ``[Errno ...]``).
"""

from __future__ import annotations

import errno


class FastStairInputError(ValueError):
  """The input is wrong: an option value out of range or contradicting another, a file whose
  content is malformed or foreign, an unknown robot or stage, a checkpoint that does not fit
  the run. A `ValueError`, so callers that catch bad values keep working."""


class InputFileNotFound(FastStairInputError, FileNotFoundError):
  """A path the user gave (a checkpoint, a policy, a robot description, a run directory, a
  result file) does not exist, or lacks a file it must hold."""


class InputNotADirectory(FastStairInputError, NotADirectoryError):
  """A path the user gave as a directory is a file, or lies under one."""


class InputIsADirectory(FastStairInputError, IsADirectoryError):
  """A path the user gave as a file is a directory."""


class InputNotWritable(FastStairInputError, PermissionError):
  """An output path the user gave cannot be created or written (permissions)."""


class DiskFull(OSError):
  """No space (or quota) left on the device while writing an output: a checkpoint, a result.
  Raised as ``DiskFull(errno.ENOSPC, message)``; what was written before is intact."""


MACHINE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS})
"""`OSError` numbers that say the machine refused a write, whatever FastStair wrote: a full disk
or quota, a permission, a read-only file system. The user's to fix, like `DiskFull`, wherever
they arise (an output's directory, a result file), so one line, not a bug report."""


def is_machine_refusal(e: BaseException) -> bool:
  """Whether `e` is an `OSError` with one of `MACHINE_ERRNOS`."""
  return isinstance(e, OSError) and e.errno in MACHINE_ERRNOS
