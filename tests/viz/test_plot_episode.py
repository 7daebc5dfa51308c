"""`faststair plot episode` rolls out on stairs and records targets and touchdowns."""

import numpy as np
import pytest

from faststair.viz.episode import PlotEpisodeArgs


def test_plot_episode_without_checkpoint(tmp_path):
  out = tmp_path / "episode.png"
  result = PlotEpisodeArgs(out=out, seconds=1.0, rise=0.12).run()
  assert out.read_bytes()[:4] == b"\x89PNG"
  errors = np.array(result["target_errors_m"])
  assert np.isfinite(errors).all() and (errors < 1.0).all()


def test_bad_inputs_are_named(tmp_path):
  with pytest.raises(FileNotFoundError, match="--checkpoint .*missing.pt: no such file"):
    PlotEpisodeArgs(checkpoint=tmp_path / "missing.pt").run()
  with pytest.raises(ValueError, match="--rise must be within"):
    PlotEpisodeArgs(rise=0.4, out=tmp_path / "x.png").run()
