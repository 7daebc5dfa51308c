"""Checks of options: the error names the option, the value and the bounds."""

import pytest

from faststair.utils.checks import output_file, require_dir_path, require_range
from faststair.utils.errors import FastStairInputError


@pytest.mark.parametrize(
  ("value", "bounds", "message"),
  [
    (0.0, dict(lo=0.0, lo_open=True, unit="s"), r"--x 0.0 is outside \(0, inf\] s$"),
    (2.5, dict(hi=1.0), r"--x 2.5 is outside \[-inf, 1\]$"),
    (float("nan"), {}, r"--x nan is outside \[-inf, inf\]$"),
    (0.05, dict(lo=0.1, hi=2.0, unit="m"), r"--x 0.05 is outside \[0.1, 2\] m$"),
  ],
)
def test_require_range_names_the_bounds(value, bounds, message):
  """Open-ended bounds included (each formatted on its own: ``inf`` is no float format)."""
  with pytest.raises(FastStairInputError, match=message):
    require_range("--x", value, **bounds)
  assert require_range("--x", 0.5, 0.1, 1.0) == 0.5


def test_a_path_of_the_wrong_kind_is_an_input_error(tmp_path):
  (tmp_path / "afile").write_text("x")
  with pytest.raises(NotADirectoryError, match="afile is a file, not a directory") as e:
    require_dir_path("--run-dir", tmp_path / "afile" / "run")
  assert isinstance(e.value, FastStairInputError)
  with pytest.raises(IsADirectoryError, match="is a directory; give a file name") as e:
    output_file("--out", tmp_path)
  assert isinstance(e.value, FastStairInputError)
