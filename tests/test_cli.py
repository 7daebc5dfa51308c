"""The `faststair` command: dispatch, help and clear errors."""

import errno
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from faststair.cli import main
from faststair.utils.errors import DiskFull, FastStairInputError, InputFileNotFound
from faststair.utils.lock import RunDirLocked
from faststair.utils.video import RendererUnavailable
from faststair.viz.planner import PlotPlannerArgs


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


def _raises(exc: BaseException):
  def run(self):
    raise exc

  return run


def _unequal_zip(self):
  return list(zip([0.1, 0.2], [0.1], strict=True))


BUGS = {
  "zip-strict": (_unequal_zip, "ValueError: zip() argument 2 is shorter than argument 1"),
  "ValueError": (_raises(ValueError("a shape only a bug makes")), "ValueError: a shape only"),
  "OSError": (_raises(OSError(errno.EIO, "Input/output error")), "OSError: [Errno 5] Input"),
  "KeyError": (_raises(KeyError("left_foot")), "KeyError: 'left_foot'"),
}


@pytest.mark.parametrize(("run", "last_line"), BUGS.values(), ids=BUGS)
def test_an_internal_error_shows_its_traceback_and_says_it_is_a_bug(
  run, last_line, monkeypatch, capsys
):
  """Not the user's to fix, however it is spelled (a ValueError included): the traceback, then
  a line saying it is a bug to report."""
  monkeypatch.delenv("FASTSTAIR_DEBUG", raising=False)
  monkeypatch.setattr(PlotPlannerArgs, "run", run)
  with pytest.raises(SystemExit) as e:
    main(["plot", "planner"])
  assert isinstance(e.value.code, str)  # printed to stderr, exit status 1
  assert e.value.code.startswith("faststair plot planner: internal error: this is a bug in ")
  assert "report it with the traceback above" in e.value.code
  err = capsys.readouterr().err
  assert err.startswith("Traceback (most recent call last):")
  assert f"in {run.__name__}\n" in err  # down to the frame that raised
  assert err.rstrip().splitlines()[-1].startswith(last_line)


USER_ERRORS = {
  "input": FastStairInputError("--tread -1.0 is outside (0, inf] m"),
  "missing file": InputFileNotFound("checkpoint not found: runs/x/model_3.pt"),
  "disk full": DiskFull(errno.ENOSPC, "no space left on device writing runs/x/model_3.pt"),
  "run dir locked": RunDirLocked("runs/x is being trained into by pid 7 on host"),
  "no renderer": RendererUnavailable("no offscreen renderer (MUJOCO_GL=egl: ...)"),
  # The machine refusing a write wherever it happens (a result file, an --out directory).
  "quota": OSError(errno.EDQUOT, "Disk quota exceeded", "eval/results.json"),
  "permission": PermissionError(errno.EACCES, "Permission denied", "/bench.json"),
  "read-only": OSError(errno.EROFS, "Read-only file system", "runs/x"),
}


@pytest.mark.parametrize("exc", USER_ERRORS.values(), ids=USER_ERRORS)
def test_a_user_error_is_one_line_unless_debugging(exc, monkeypatch, capsys):
  monkeypatch.delenv("FASTSTAIR_DEBUG", raising=False)
  monkeypatch.setattr(PlotPlannerArgs, "run", _raises(exc))
  with pytest.raises(SystemExit) as e:
    main(["plot", "planner"])
  hint = "(FASTSTAIR_DEBUG=1 shows the traceback)"
  assert e.value.code == f"faststair plot planner: error: {exc}\n{hint}"
  assert "Traceback" not in capsys.readouterr().err
  monkeypatch.setenv("FASTSTAIR_DEBUG", "1")
  with pytest.raises(type(exc)) as raw:
    main(["plot", "planner"])
  assert raw.value is exc


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), SystemExit(3)], ids=["ctrl-c", "exit"])
def test_interrupts_and_exits_pass_through_untouched(exc, monkeypatch, capsys):
  monkeypatch.setattr(PlotPlannerArgs, "run", _raises(exc))
  with pytest.raises(type(exc)) as e:
    main(["plot", "planner"])
  assert e.value is exc
  assert capsys.readouterr().err == ""


def test_a_bad_option_is_one_line_without_traceback(tmp_path, capsys):
  """A real bad input, refused before any work (no file is written)."""
  out = tmp_path / "p.png"
  with pytest.raises(SystemExit) as e:
    main(["plot", "planner", "--out", str(out), "--tread", "0"])
  assert e.value.code == (
    "faststair plot planner: error: --tread 0.0 is outside (0, inf] m\n"
    "(FASTSTAIR_DEBUG=1 shows the traceback)"
  )
  assert "Traceback" not in capsys.readouterr().err
  assert not out.exists()
