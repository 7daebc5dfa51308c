"""`faststair eval terminations`: episodes that end early, per terrain type and disturbance
scale, on the training env of the checkpoint's stage."""

import json

import pytest

from faststair.eval.terminations import EvalTerminationsArgs, TerminationsResult


@pytest.fixture(scope="module")
def result(zero_policy, tmp_path_factory):
  ckpt, _ = zero_policy
  out = tmp_path_factory.mktemp("terminations")
  args = EvalTerminationsArgs(
    policy=ckpt,
    num_robots=8,
    duration=3.0,
    disturbance_scales=(1.0, 0.0),
    max_initial_level=0,
    device="cpu",
    out=out,
  )
  return args.run(), out


def test_a_default_pose_policy_falls_on_every_tile_type_within_seconds(result):
  """Zero actions hold the default pose, and a G1 held there topples in ~1.4 s: nearly every
  robot ends its episode early, by the fall test, with or without disturbances."""
  res, _ = result
  assert [r.disturbance_scale for r in res.runs] == [1.0, 0.0]
  for run in res.runs:
    assert sum(c.robots for c in run.by_terrain.values()) == 8
    assert set(run.by_terrain) <= {"flat", "rough", "stairs_up", "stairs_down"}
    assert run.ended_early_share() >= 0.75
    assert all(c.mean_initial_level == 0.0 for c in run.by_terrain.values())  # all on row 0
    for counts in run.by_terrain.values():
      assert counts.ended_early <= counts.robots
      assert sum(counts.causes.values()) >= counts.ended_early  # each at least once
      assert counts.causes.get("fell_over", 0) > 0 or counts.ended_early == 0
      if counts.median_first_end_s is not None:
        assert 0.3 < counts.median_first_end_s < 3.0
      assert "time_out" not in counts.causes  # time-outs are not early ends


def test_the_result_file_reads_back_and_a_missing_field_is_named(result, tmp_path):
  res, out = result
  path = out / "terminations.json"
  assert TerminationsResult.read(path) == res
  data = json.loads(path.read_text())
  del data["runs"][1]["by_terrain"][next(iter(data["runs"][1]["by_terrain"]))]["ended_early"]
  bad = tmp_path / "terminations.json"
  bad.write_text(json.dumps(data))
  with pytest.raises(ValueError, match=r"runs.1.by_terrain.\w+.ended_early' is missing"):
    TerminationsResult.read(bad)
