"""Quiet env builds still show the lines a user must see."""

from __future__ import annotations

from faststair.utils.console import quiet_stdout


def test_quiet_stdout_keeps_warnings_and_errors(capsys):
  with quiet_stdout():
    print("| term | weight |")
    print("[WARNING] CUDA Graphs disabled: the model has plugins")
    print("  [ERROR] no contact", end="")
    print(" buffer")
  with quiet_stdout(False):
    print("verbose table")
  assert capsys.readouterr().out.splitlines() == [
    "[WARNING] CUDA Graphs disabled: the model has plugins",
    "  [ERROR] no contact buffer",
    "verbose table",
  ]
