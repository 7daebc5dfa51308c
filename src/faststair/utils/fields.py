"""The fields of FastStair's JSON files, read as types.

A file format's reader (its ``from_json``) takes every field through `Fields`, so a missing or
malformed one is a `FieldError` naming the field by its path in the file
(``policies.hold.mae``); `reading` adds the file's name. Nothing is filled in: a field that is
not there is an error, never a default.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from faststair.utils.errors import FastStairInputError, InputFileNotFound


class FieldError(FastStairInputError):
  """A field missing or malformed; the message names the field (`reading`: and the file)."""


def _kind(value: Any) -> str:
  return "null" if value is None else type(value).__name__


class Fields:
  """A JSON object's fields, at `path` in its file, read as types."""

  def __init__(self, d: Any, path: str = ""):
    if not isinstance(d, Mapping):
      raise FieldError(f"{path or 'the file'} must be a JSON object, got a {_kind(d)}")
    self.d, self.path = d, path

  def name(self, key: str) -> str:
    """`key`'s path in the file."""
    return f"{self.path}.{key}" if self.path else key

  def only(self, allowed, what: str = "the object") -> None:
    """An error naming the fields outside `allowed` (a reader's known fields), if any; `what`
    names the object where it has no path."""
    unknown = set(self.d) - set(allowed)
    if unknown:
      raise FieldError(f"{self.path or what} has unknown fields {sorted(unknown)}")

  def __contains__(self, key: str) -> bool:
    return key in self.d

  def keys(self) -> list[str]:
    return list(self.d)

  def raw(self, key: str) -> Any:
    """The value as the file has it; an error naming the field if it is missing."""
    if key not in self.d:
      raise FieldError(f"the field {self.name(key)!r} is missing")
    return self.d[key]

  def _bad(self, key: str, what: str) -> FieldError:
    return FieldError(f"{self.name(key)} must be {what}, got {self.d[key]!r}")

  def obj(self, key: str) -> Fields:
    """A nested object."""
    return Fields(self.raw(key), self.name(key))

  def elements(self, key: str) -> Fields:
    """A list, its elements as fields ``key.0``, ``key.1``, ... (in order)."""
    v = self.raw(key)
    if not isinstance(v, list):
      raise self._bad(key, "a list")
    return Fields({str(i): x for i, x in enumerate(v)}, self.name(key))

  def text(self, key: str, *, empty: bool = False) -> str:
    v = self.raw(key)
    if not isinstance(v, str) or not (v or empty):
      raise self._bad(key, "a string" if empty else "a non-empty string")
    return v

  def integer(self, key: str, *, minimum: int | None = None) -> int:
    v = self.raw(key)
    if isinstance(v, bool) or not isinstance(v, int) or (minimum is not None and v < minimum):
      raise self._bad(key, "an integer" + (f" >= {minimum}" if minimum is not None else ""))
    return v

  def number(self, key: str) -> float:
    v = self.raw(key)
    if not _is_number(v):
      raise self._bad(key, "a number")
    return float(v)

  def flag(self, key: str) -> bool:
    v = self.raw(key)
    if not isinstance(v, bool):
      raise self._bad(key, "true or false")
    return v

  def number_or_none(self, key: str) -> float | None:
    return None if self.raw(key) is None else self.number(key)

  def text_or_none(self, key: str) -> str | None:
    return None if self.raw(key) is None else self.text(key)

  def numbers(self, key: str, *, length: int | None = None, none: bool = False) -> tuple:
    """A list of numbers (floats; `none`: null entries allowed), of `length` if given."""
    v = self.raw(key)
    ok = isinstance(v, list) and all(_is_number(x) or (none and x is None) for x in v)
    if not ok or (length is not None and len(v) != length):
      of = f"{length} " if length is not None else ""
      raise self._bad(key, f"a list of {of}numbers" + (" (or nulls)" if none else ""))
    return tuple(None if x is None else float(x) for x in v)

  def integers(self, key: str, *, minimum: int | None = None) -> tuple[int, ...]:
    v = self.raw(key)
    ok = isinstance(v, list) and all(
      isinstance(x, int) and not isinstance(x, bool) and (minimum is None or x >= minimum)
      for x in v
    )
    if not ok:
      at_least = f" >= {minimum}" if minimum is not None else ""
      raise self._bad(key, f"a list of integers{at_least}")
    return tuple(v)

  def flags(self, key: str) -> tuple[bool, ...]:
    v = self.raw(key)
    if not isinstance(v, list) or not all(isinstance(x, bool) for x in v):
      raise self._bad(key, "a list of true/false")
    return tuple(v)

  def texts(self, key: str) -> tuple[str, ...]:
    v = self.raw(key)
    if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
      raise self._bad(key, "a non-empty list of non-empty strings")
    return tuple(v)

  def choice(self, key: str, choices: tuple[str, ...]) -> str:
    v = self.raw(key)
    if v not in choices:
      raise self._bad(key, f"one of {list(choices)}")
    return v


def _is_number(v: Any) -> bool:
  return isinstance(v, int | float) and not isinstance(v, bool)


@contextlib.contextmanager
def reading(source: Path | str) -> Iterator[None]:
  """The input errors in reading `source`'s content (a `FieldError`, a type's own check of
  the values, any other `FastStairInputError`) as one `FastStairInputError` that names
  `source`, of the same type (a missing file inside stays an `InputFileNotFound`, so a
  ``FileNotFoundError``). Anything else is a bug in the reader and keeps its traceback (a plain
  `ValueError`, `KeyError` or `TypeError` passes through unchanged)."""
  try:
    yield
  except FastStairInputError as e:
    # Every input error takes one message argument (faststair.utils.errors).
    raise type(e)(f"{source}: {e}") from None


def read_json(path: Path, what: str) -> Any:
  """The parsed content of `path`, a `what` (for the messages): a missing file or one that is
  not JSON is an error naming it."""
  path = Path(path)
  if not path.is_file():
    raise InputFileNotFound(f"{what} not found: {path}")
  try:
    return json.loads(path.read_text())
  except (json.JSONDecodeError, UnicodeDecodeError) as e:
    raise FastStairInputError(f"{path} is not valid JSON, so not a {what} ({e})") from None
