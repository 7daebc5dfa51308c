"""An eval's ``results.json`` as a type (`EvalResults`): each kind written and read back
equal; a missing or malformed field is an error naming the file and the field."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from faststair.eval.results import (
  EvalResults,
  FootholdEval,
  FootholdPoint,
  SpeedsRun,
  SuccessEval,
  SuccessPoint,
  VelocityEval,
  VelocityRun,
)

ARGS = {
  "policy": ["a=a.pt", "b=b.pt"],
  "num_robots": 10,
  "duration": 20.0,
  "step_height": 0.25,
  "tread": 0.3,
  "out": "eval",
  "perception": "ground-truth",
  "device": "cpu",
  "seed": 0,
}


def _results(experiment, **args) -> EvalResults:
  return EvalResults.of_run("faststair eval ...", ARGS | args, experiment)


SUCCESS = _results(
  SuccessEval(
    direction="down",
    policies={
      "a": SpeedsRun(
        checkpoint="a.pt",
        perception="ground-truth",
        engine="mujoco",
        by_speed={
          0.5: SuccessPoint(
            success_ratio=1.0, fall_ratio=0.0, median_reach_m=5.1, video="videos/a_0.5mps.mp4"
          ),
          2.0: SuccessPoint(success_ratio=0.3, fall_ratio=0.6, median_reach_m=2.5),
        },
      ),
      # "b (camera)": as a file written before the engine and the reach were recorded holds it
      "b (camera)": SpeedsRun(
        checkpoint="b.pt",
        perception="camera",
        by_speed={
          0.5: SuccessPoint(success_ratio=0.9, fall_ratio=0.1),
          2.0: SuccessPoint(success_ratio=0.0, fall_ratio=1.0),
        },
      ),
    },
  ),
  direction="down",
  speeds=[0.5, 2.0],
)
VELOCITY = _results(
  VelocityEval(
    vx_range=(-0.3, 1.6),
    resample_s=3.0,
    terrain="flat",
    policies={
      "a": VelocityRun(
        checkpoint="a.pt",
        perception="ground-truth",
        engine="mjlab",
        mae=(0.1, 0.3, 0.2),
        median_mae=0.2,
        mean_mae=0.2,
        fall_ratio=0.1,
      )
    },
  ),
  vx_range=(-0.3, 1.6),
  resample_s=3.0,
  terrain="flat",
)
FOOTHOLD = _results(
  FootholdEval(
    policies={
      "a": SpeedsRun(
        checkpoint="a.pt",
        perception="ground-truth",
        by_speed={0.4: FootholdPoint(mean_m=0.05, touchdowns=40, late_touchdowns=2)},
      )
    }
  ),
  speeds=[0.4],
)


@pytest.mark.parametrize("results", [SUCCESS, VELOCITY, FOOTHOLD], ids=lambda r: r.kind)
def test_the_file_round_trips(results, tmp_path):
  path = results.write(tmp_path)
  assert EvalResults.read(path) == results
  d = json.loads(path.read_text())
  # The layout the report and the figures read: every option under "args", the speeds as
  # keys beside a policy's checkpoint and perception.
  assert d["eval"] == results.kind and d["args"]["step_height"] == 0.25
  assert set(d["args"]) == set(ARGS) | set(results.experiment.KEYS) | (
    {"speeds"} if results.kind != "velocity" else set()
  )
  if results.kind == "success":
    assert d["args"]["direction"] == "down"
    assert set(d["policies"]["a"]) == {"checkpoint", "perception", "engine", "0.5", "2"}
    assert d["policies"]["a"]["0.5"]["video"] == "videos/a_0.5mps.mp4"
    assert "video" not in d["policies"]["a"]["2"]  # recorded without --video-dir
    assert d["policies"]["a"]["2"]["median_reach_m"] == 2.5
    # a policy recorded without them (an older file) writes back without them
    assert set(d["policies"]["b (camera)"]) == {"checkpoint", "perception", "0.5", "2"}
    assert set(d["policies"]["b (camera)"]["2"]) == {"success_ratio", "fall_ratio"}
  assert results.setup.num_robots == 10 and results.options["device"] == "cpu"


def test_a_foothold_speed_without_touchdowns_reads_back_as_nan(tmp_path):
  run = FOOTHOLD.policies["a"]
  none = FootholdPoint(mean_m=math.nan, touchdowns=0, late_touchdowns=0)
  results = _results(
    FootholdEval(policies={"a": SpeedsRun(**{**vars(run), "by_speed": {0.4: none}})}),
    speeds=[0.4],
  )
  point = EvalResults.read(results.write(tmp_path)).policies["a"].by_speed[0.4]
  assert math.isnan(point.mean_m) and point.touchdowns == 0


@pytest.mark.parametrize(
  ("results", "path", "field"),
  [
    (SUCCESS, ("policies", "a", "2"), "success_ratio"),
    (SUCCESS, ("args",), "direction"),
    (SUCCESS, ("args",), "step_height"),
    (VELOCITY, ("policies", "a"), "median_mae"),
    (VELOCITY, ("policies", "a"), "fall_ratio"),
    (VELOCITY, ("args",), "terrain"),
    (VELOCITY, ("args",), "resample_s"),
    (FOOTHOLD, ("policies", "a", "0.4"), "late_touchdowns"),
    (FOOTHOLD, ("policies", "a"), "perception"),
    (FOOTHOLD, (), "command"),
  ],
)
def test_a_missing_field_names_the_file_and_the_field(results, path, field, tmp_path):
  d = results.to_json()
  node = d
  for key in path:
    node = node[key]
  del node[field]
  (tmp_path / "results.json").write_text(json.dumps(d))
  name = ".".join((*path, field))
  with pytest.raises(ValueError, match=rf"results\.json: the field '{name}' is missing"):
    EvalResults.read(tmp_path / "results.json")


@pytest.mark.parametrize(
  ("results", "change", "message"),
  [
    (SUCCESS, {"eval": "agility"}, r"eval must be one of \['success', 'velocity', 'foothold'\]"),
    (
      SUCCESS,
      {"policies": {"a": {"checkpoint": "a.pt", "perception": "ground-truth"}}},
      r"policies.a holds no commanded speed",
    ),
    (
      SUCCESS,
      {"policies": {"a": {"checkpoint": "a.pt", "perception": "ground-truth", "fast": {}}}},
      r"policies.a.fast: not a commanded speed",
    ),
    (
      SUCCESS,
      {
        "policies": SUCCESS.to_json()["policies"]
        | {
          "c": {
            "checkpoint": "c.pt",
            "perception": "camera",
            "0.5": {"success_ratio": 0.5, "fall_ratio": 0.5},
          }
        }
      },
      r"policies.c ran the speeds \[0.5\], not \[0.5, 2.0\]",
    ),
    (VELOCITY, {"policies": {}}, r"no policy was evaluated"),
    (
      VELOCITY,
      {"policies": {"a": VELOCITY.to_json()["policies"]["a"] | {"engine": "physx"}}},
      r"policies.a.engine must be one of \['mjlab', 'mujoco'\]",
    ),
    (
      FOOTHOLD,
      {"args": FOOTHOLD.to_json()["args"] | {"num_robots": 0}},
      r"args.num_robots must be an integer >= 1, got 0",
    ),
  ],
  ids=["kind", "no-speed", "speed-key", "other-speeds", "no-policy", "engine", "num-robots"],
)
def test_a_malformed_field_names_the_file_and_the_field(results, change, message, tmp_path):
  (tmp_path / "results.json").write_text(json.dumps(results.to_json() | change))
  with pytest.raises(ValueError, match=r"results\.json: " + message):
    EvalResults.read(tmp_path / "results.json")


@pytest.mark.parametrize(
  ("terrain", "step_height", "ground"),
  [
    ("flat", 0.25, "flat ground"),
    ("stairs", 0.25, "25 cm stairs"),
    ("stairs", 0.1, "10 cm stairs"),
  ],
)
def test_a_velocity_eval_names_the_ground_it_ran_on(terrain, step_height, ground, tmp_path):
  """The report's heading and the figure's title say flat ground for a flat run (M1), not the
  --step-height it did not use."""
  from faststair.eval.figures import plot_velocity, velocity_title
  from faststair.eval.report import _section_eval

  ex = VelocityEval(
    vx_range=(0.3, 1.0), resample_s=3.0, terrain=terrain, policies=VELOCITY.experiment.policies
  )
  run = _results(ex, vx_range=(0.3, 1.0), resample_s=3.0, terrain=terrain, step_height=step_height)
  assert ex.ground(run.setup) == ground
  assert velocity_title(run) == f"Velocity tracking, v_x ~ U(0.3, 1.0) every 3 s, {ground}"
  lines = _section_eval(run, tmp_path / "results.json", tmp_path)
  assert f"### Velocity tracking, v_x ~ U(0.3, 1.0) every 3 s, {ground}" in lines
  plot_velocity(run, tmp_path / "velocity.png")
  assert (tmp_path / "velocity.png").stat().st_size > 0


@pytest.mark.parametrize(
  ("options", "perception", "engine"),
  [
    ({"engine": "mjlab", "device": "cpu"}, "ground-truth", "mjlab"),
    ({"engine": "auto", "device": "cpu"}, "ground-truth", "mujoco"),
    ({"engine": "auto", "device": "cpu"}, "camera", "mjlab"),  # depth rays: mjlab only
    ({"engine": "auto", "device": "cuda:0"}, "ground-truth", "mjlab"),
    ({"engine": "auto", "device": "auto"}, "ground-truth", None),  # it does not say
    ({"device": "cpu"}, "ground-truth", None),  # from before --engine
  ],
)
def test_a_file_from_before_the_engine_record_names_it_from_its_options(
  options, perception, engine
):
  run = VelocityRun(
    checkpoint="a.pt", perception=perception, mae=(0.1,), median_mae=0.1, mean_mae=0.1,
    fall_ratio=0.0,
  )  # fmt: skip
  experiment = VelocityEval(
    vx_range=(0.3, 1.0), resample_s=3.0, terrain="flat", policies={"a": run}
  )
  args = {k: v for k, v in ARGS.items() if k != "device"} | options
  results = _results(experiment, vx_range=[0.3, 1.0], resample_s=3.0, terrain="flat", **args)
  assert results.engine_of(run) == engine
  recorded = replace(run, engine="mujoco")
  assert results.engine_of(recorded) == "mujoco"  # the record wins over the options
