"""The `faststair` command: dispatch, help and clear errors."""

import subprocess
import sys

import pytest

from faststair.cli import main


def test_plot_planner_through_the_cli(tmp_path):
  out = tmp_path / "p.png"
  main(["plot", "planner", "--out", str(out), "--steps", "3"])
  assert out.stat().st_size > 0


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


def test_console_script_is_installed():
  res = subprocess.run(
    [sys.executable, "-m", "faststair.cli", "bench", "planner", "--help"],
    capture_output=True,
    text=True,
    check=True,
  )
  assert "--batch-sizes" in res.stdout
