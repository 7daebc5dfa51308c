"""A sim2sim run's ``<scene>.json`` as a type (`Sim2SimResult`): written and read back equal,
for each scene and the optional video and camera fields; a missing or malformed field is an
error naming the file and the field."""

from __future__ import annotations

import json

import pytest

from faststair.rl.sim2sim_result import (
  MapQuality,
  Sim2SimResult,
  Sim2SimVideo,
  StairsOutcome,
  TowerOutcome,
)

STAIRS = Sim2SimResult(
  scene="stairs15",
  command="faststair sim2sim --policy p.onnx",
  policy="p.onnx",
  perception="ground-truth",
  simulated_s=24.0,
  fell_at_s=None,
  control_rate_hz=50.0,
  real_time_factor=3.5,
  compute_ms_mean=0.4,
  compute_ms_max=1.9,
  deadline_misses=0,
  peak_speed_mps=1.55,
  outcome=StairsOutcome(rise_m=0.15, final_x_m=7.2, passed_descent=True),
  video=None,
  map_quality=None,
)
TOWER = Sim2SimResult(
  scene="tower",
  command="",
  policy="p.onnx",
  perception="camera",
  simulated_s=7.5,
  fell_at_s=7.5,
  control_rate_hz=100.0,
  real_time_factor=0.8,
  compute_ms_mean=0.5,
  compute_ms_max=12.0,
  deadline_misses=3,
  peak_speed_mps=1.1,
  outcome=TowerOutcome(
    steps=33, rise_m=0.17, reached_top=False, time_to_top_s=None, paper_time_to_top_s=12.0
  ),
  video=Sim2SimVideo(path="v.mp4", fps=25.0, frames=188, render_ms_mean=4.0),
  map_quality=MapQuality(rmse_m=0.02, coverage=0.6, perception_ms_mean=9.0),
  engine="mjlab",
)


@pytest.mark.parametrize("result", [STAIRS, TOWER], ids=["stairs15", "tower"])
def test_the_file_round_trips(result, tmp_path):
  path = result.write(tmp_path)
  assert path == tmp_path / f"{result.scene}.json"
  assert Sim2SimResult.read(path) == result
  # The layout `faststair report` and earlier runs read: flat, the outcome's fields beside the
  # timing, ``fell`` from ``fell_at_s``.
  d = json.loads(path.read_text())
  assert d["fell"] is (result.fell_at_s is not None)
  assert ("reached_top" in d) is (result.scene == "tower")
  assert ("video" in d) is (result.video is not None)
  # The engine where the run recorded one; a result written before it was recorded reads back
  # without (STAIRS stands for one).
  assert d.get("engine") == result.engine


@pytest.mark.parametrize(
  ("result", "field"),
  [
    (STAIRS, "peak_speed_mps"),
    (STAIRS, "passed_descent"),
    (STAIRS, "command"),
    (TOWER, "time_to_top_s"),
    (TOWER, "map_coverage"),  # the camera's perception writes the map's quality
    (TOWER, "video_frames"),  # a clip's fields come together
  ],
)
def test_a_missing_field_names_the_file_and_the_field(result, field, tmp_path):
  d = result.to_json()
  del d[field]
  (tmp_path / "run.json").write_text(json.dumps(d))
  with pytest.raises(ValueError, match=rf"run\.json: the field '{field}' is missing"):
    Sim2SimResult.read(tmp_path / "run.json")


@pytest.mark.parametrize(
  ("field", "value", "message"),
  [
    ("scene", "canyon", r"scene must be one of \['stairs15', 'tower'\], got 'canyon'"),
    ("deadline_misses", 1.5, r"deadline_misses must be an integer >= 0, got 1.5"),
    ("fell", True, r"fell is True, but fell_at_s is None"),
    ("perception", "lidar", r"perception must be one of \['ground-truth', 'camera'\]"),
    ("engine", "warp", r"engine must be one of \['mjlab', 'mujoco'\], got 'warp'"),
  ],
)
def test_a_malformed_field_names_the_file_and_the_field(field, value, message, tmp_path):
  d = STAIRS.to_json() | {field: value}
  (tmp_path / "run.json").write_text(json.dumps(d))
  with pytest.raises(ValueError, match=r"run\.json: " + message):
    Sim2SimResult.read(tmp_path / "run.json")


def test_a_file_that_is_not_json_is_named(tmp_path):
  (tmp_path / "tower.json").write_text("{not json")
  with pytest.raises(ValueError, match=r"tower\.json is not valid JSON"):
    Sim2SimResult.read(tmp_path / "tower.json")
  with pytest.raises(FileNotFoundError, match=r"sim2sim result not found: .*gone\.json"):
    Sim2SimResult.read(tmp_path / "gone.json")
