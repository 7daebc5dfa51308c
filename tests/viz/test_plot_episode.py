"""`faststair plot episode` rolls out on stairs and records targets and touchdowns."""

import numpy as np
import pytest

from faststair.viz.episode import PlotEpisodeArgs


def test_plot_episode_without_checkpoint(tmp_path, monkeypatch, figure):
  """The default pose does not step: each foot touches down once as the robot settles after
  its reset, and only the foot in swing then has a target, a step away from where it lands.
  The figure draws the terrain and both feet's markers (red: left, cyan: right)."""
  from faststair.viz import episode

  recorded, rollout = {}, episode.rollout

  def keep(args):  # what the rollout records, as the figure gets it
    recorded.update(rollout(args))
    return recorded

  monkeypatch.setattr(episode, "rollout", keep)
  out = tmp_path / "episode.png"
  result = PlotEpisodeArgs(out=out, seconds=1.0, rise=0.12).run()
  assert len(recorded["base"]) == len(recorded["hits"]) == 50  # 1 s of 20 ms steps
  assert result["falls"] == recorded["falls"] == []
  assert result["touchdowns"] == 2 and sorted(s for s, _ in recorded["touchdowns"]) == [0, 1]
  [(side, target, landed)] = recorded["targets"]
  assert any(s == side and np.array_equal(p, landed) for s, p in recorded["touchdowns"])
  [error] = result["target_errors_m"]
  assert error == pytest.approx(np.linalg.norm(target[:2] - landed[:2])) and 0.05 < error < 0.5
  px = figure(out, size=(990, 770), colours=("tab:red", "tab:cyan"), min_share=3e-5)
  assert px.ink() > 0.05  # the elevation map's hits cover the staircase


def test_bad_inputs_are_named(tmp_path):
  with pytest.raises(FileNotFoundError, match="--checkpoint .*missing.pt: no such file"):
    PlotEpisodeArgs(checkpoint=tmp_path / "missing.pt").run()
  with pytest.raises(ValueError, match="--rise must be within"):
    PlotEpisodeArgs(rise=0.4, out=tmp_path / "x.png").run()
