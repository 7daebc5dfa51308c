"""The `faststair` command: dispatch, help and clear errors."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from faststair.cli import main


def test_plot_planner_through_the_cli(tmp_path, figure):
  out = tmp_path / "p.png"
  main(["plot", "planner", "--out", str(out), "--steps", "3"])
  # 11 x 8 in at 110 dpi; the left (red) and right (cyan) footholds are drawn.
  figure(out, size=(1210, 880), colours=("tab:red", "tab:cyan"))


def test_unknown_command_names_it():
  with pytest.raises(SystemExit, match=r"unknown command 'planer'; choose from \[.*'planner'.*\]"):
    main(["bench", "planer"])
  with pytest.raises(SystemExit, match="unknown command 'trian'"):
    main(["trian"])


def test_usage_lists_every_command(capsys):
  main([])
  text = capsys.readouterr().out
  for cmd in ("train pretrain", "bench planner", "bench env", "plot planner", "plot episode"):
    assert f"faststair {cmd}" in text


def _console_script(*args: str) -> subprocess.CompletedProcess:
  """Run the installed `faststair` entry point (the venv's console script, not `-m`)."""
  exe = shutil.which("faststair", path=str(Path(sys.executable).parent))
  assert exe, f"no faststair console script beside {sys.executable} (pip install -e .)"
  return subprocess.run([exe, *args], capture_output=True, text=True, timeout=120)


def test_console_script_is_installed():
  res = _console_script("bench", "planner", "--help")
  assert res.returncode == 0, res.stderr
  assert "usage: faststair bench planner" in res.stdout and "--batch-sizes" in res.stdout
  res = _console_script("trian")
  assert res.returncode == 1 and res.stdout == ""
  assert res.stderr.startswith("faststair: unknown command 'trian'; choose from [")
  assert "faststair train pretrain" in res.stderr  # followed by the usage
