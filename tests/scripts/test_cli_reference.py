"""docs/cli.md is every command's current ``--help`` (scripts/docs/cli_reference.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "docs" / "cli_reference.py"


def test_the_command_reference_is_current():
  res = subprocess.run([sys.executable, str(SCRIPT), "--check"], capture_output=True, text=True)
  assert res.returncode == 0, res.stderr


def test_the_check_sees_a_changed_option(tmp_path, monkeypatch):
  sys.path.insert(0, str(SCRIPT.parent))
  try:
    import cli_reference
  finally:
    sys.path.remove(str(SCRIPT.parent))
  page = cli_reference.DOC.read_text()
  assert "--num-envs INT" in page and "faststair train stage1-only" in page
  stale = tmp_path / "cli.md"
  stale.write_text(page.replace("--num-envs INT", "--envs INT", 1))
  monkeypatch.setattr(cli_reference, "DOC", stale)
  monkeypatch.setattr(sys, "argv", ["cli_reference.py", "--check"])
  try:
    cli_reference.main()
  except SystemExit as e:
    assert e.code == 1
  else:
    raise AssertionError("a stale page passed the check")
  # Rewrapped boxes are the same page.
  stale.write_text(page.replace("│ ", "│\n "))
  cli_reference.main()
