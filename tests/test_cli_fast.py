"""A CLI that answers at once: `faststair --help` and every command's ``--help`` load only the
options (no torch, mjlab, matplotlib, ...), and training's one line per iteration."""

import dataclasses
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from faststair.cli import COMMANDS, command_class
from faststair.rl.progress import progress_line

HEAVY = ("torch", "mjlab", "matplotlib", "mujoco", "warp", "onnx", "onnxruntime", "scipy")
"""Libraries no ``--help`` may import (each takes from a quarter of a second to seconds)."""

ENTRIES = [
  (name, sub, target)
  for name, entry in COMMANDS.items()
  for sub, target in (entry.items() if isinstance(entry, dict) else [("", entry)])
]


def _python(code: str) -> subprocess.CompletedProcess:
  """`code` in a fresh interpreter (this one has long imported torch)."""
  return subprocess.run(
    [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
  )


@pytest.mark.parametrize(("name", "sub", "target"), ENTRIES)
def test_every_entry_names_a_command(name, sub, target):
  cls = command_class(target)
  assert dataclasses.is_dataclass(cls) and callable(getattr(cls, "run", None)), target
  assert (cls.__doc__ or "").strip(), f"{target} has no one-line doc for the usage"


def test_console_script_help_lists_every_command():
  exe = shutil.which("faststair", path=str(Path(sys.executable).parent))
  assert exe, f"no faststair console script beside {sys.executable} (pip install -e .)"
  res = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=300)
  assert res.returncode == 0, res.stderr
  for name, sub, target in ENTRIES:
    doc = command_class(target).__doc__.strip().splitlines()[0]
    command = f"{name} {sub}".strip()
    assert re.search(rf"^  faststair {command} +{re.escape(doc)}$", res.stdout, re.M), command


def test_importing_the_cli_imports_neither_torch_nor_mjlab():
  res = _python("import faststair.cli, sys; print('torch' in sys.modules, 'mjlab' in sys.modules)")
  assert res.returncode == 0, res.stderr
  assert res.stdout.split() == ["False", "False"]


def test_every_help_imports_no_heavy_library():
  """`faststair --help` and each `faststair COMMAND [SUB] --help`, in one fresh process: each
  prints its usage and exits 0, and none of them imported torch, mjlab, matplotlib, ..."""
  argvs = [[]] + [[name, sub] if sub else [name] for name, sub, _ in ENTRIES]
  code = f"""
import contextlib, io, sys
from faststair.cli import main
for argv in {argvs!r}:
  out = io.StringIO()
  with contextlib.redirect_stdout(out):
    try:
      main(argv + ["--help"])
    except SystemExit as e:
      assert e.code in (0, None), (argv, e.code)
  assert out.getvalue().startswith("usage: faststair"), (argv, out.getvalue()[:200])
print([m for m in {HEAVY!r} if m in sys.modules])
"""
  res = _python(code)
  assert res.returncode == 0, res.stderr
  assert res.stdout.strip() == "[]"


def test_a_crash_in_native_code_prints_the_python_stack():
  # A segmentation fault under the CLI (as MuJoCo's narrowphase once gave an AMP chunk) still
  # names the Python frames it happened under.
  r = _python(
    "import ctypes\n"
    "from faststair.cli import main\n"
    "main(['--help'])\n"
    "def crash_in_native_code():\n"
    "  ctypes.string_at(0)\n"
    "crash_in_native_code()\n"
  )
  assert r.returncode != 0
  assert "Fatal Python error: Segmentation fault" in r.stderr
  assert "crash_in_native_code" in r.stderr


def test_progress_line_mid_run():
  line = progress_line(
    "pretrain", 11, 3000, start=0, elapsed_s=24.0, env_steps_per_s=8123.4,
    mean_reward=1.2344, terrain_level=1.5, foothold_r=0.5, planner_ms=12.061,
  )  # fmt: skip
  # 12 of 3000 done in 24 s: 2 s each, 2988 to go.
  assert line == (
    "[faststair] pretrain it   12/3000 [..........]   0.4% ETA 1:39:36    8123 env-steps/s  "
    "reward   1.234  terrain 1.50  foothold r 0.500  planner 12.06 ms"
  )


def test_progress_line_shows_nan_as_a_dash_and_times_a_resume_from_its_start():
  line = progress_line(
    "lora", 7, 10, start=5, elapsed_s=30.0, env_steps_per_s=12.0,
    mean_reward=math.nan, terrain_level=math.nan, foothold_r=0.345, planner_ms=5.5,
  )  # fmt: skip
  # Resumed at iteration 5: 3 iterations in 30 s, 2 left.
  assert line == (
    "[faststair] lora it  8/10 [########..]  80.0% ETA 0:00:20      12 env-steps/s  "
    "reward       -  terrain    -  foothold r 0.345  planner  5.50 ms"
  )


def test_progress_line_eta_counts_hours_past_a_day_and_ends_at_zero():
  kw = dict(
    env_steps_per_s=1e5, mean_reward=-3.0, terrain_level=2.0, foothold_r=0.1, planner_ms=1.0
  )
  first = progress_line("expert-low", 0, 1001, start=0, elapsed_s=100.0, **kw)
  assert (
    " it    1/1001 [..........]   0.1% ETA 27:46:40  100000 env-steps/s  reward  -3.000" in first
  )
  last = progress_line("expert-low", 1000, 1001, start=0, elapsed_s=5e4, **kw)
  assert " it 1001/1001 [##########] 100.0% ETA 0:00:00 " in last
