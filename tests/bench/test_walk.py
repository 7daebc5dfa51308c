"""The walking protocol's scores, by hand, and its bad input."""

from __future__ import annotations

import json
import math

import pytest
import torch

from faststair.bench.walk import (
  ArmScores,
  BenchWalkArgs,
  CheckpointScore,
  check_walk_args,
  speed_score,
)
from faststair.utils.errors import FastStairInputError


def test_speed_score_by_hand():
  # 0.6 m/s for 10 s = 6 m. Robots: 6 m (1.0), 3 m (0.5), 9 m (capped at 1), -1 m (0, fell).
  s = speed_score(
    0.6,
    10.0,
    distance=torch.tensor([6.0, 3.0, 9.0, -1.0]),
    fell=torch.tensor([False, False, False, True]),
    single=torch.tensor([250.0, 0.0, 300.0, 10.0]),
    lived=torch.tensor([500.0, 500.0, 500.0, 20.0]),
  )
  assert s.distance_ratio == pytest.approx((1.0 + 0.5 + 1.0 + 0.0) / 4)
  assert s.falls == pytest.approx(0.25)
  assert s.single_support == pytest.approx((0.5 + 0.0 + 0.6 + 0.5) / 4)
  assert math.isnan(s.forward_speed) and math.isnan(s.touchdowns_per_s)  # not given


def test_the_diagnostics_by_hand():
  # Two robots at 0.02 s a step: 500 steps at 0.5 m/s on average, 2,500 touchdowns in 10 s
  # (2.5 per s), a 0.2 rad drift; 100 steps (a fall at 2 s) at 0.1 m/s, 10 touchdowns (5 per s).
  s = speed_score(
    0.6,
    10.0,
    distance=torch.tensor([5.0, 0.2]),
    fell=torch.tensor([False, True]),
    single=torch.tensor([250.0, 50.0]),
    lived=torch.tensor([500.0, 100.0]),
    dt=0.02,
    forward=torch.tensor([250.0, 10.0]),
    turn=torch.tensor([0.2, -1.0]),
    touchdowns=torch.tensor([25.0, 10.0]),
  )
  assert s.forward_speed == pytest.approx((0.5 + 0.1) / 2)
  assert s.heading_drift == pytest.approx(0.6)  # |0.2| and |-1.0|
  assert s.heading_turn == pytest.approx(-0.4)  # one turned left, one further right
  assert s.touchdowns_per_s == pytest.approx((2.5 + 5.0) / 2)
  score = CheckpointScore(
    iteration=1, env_steps=1, walk_score=0.5, falls=0.5, single_support=0.5, speeds=(s, s)
  )
  assert score.diagnostics() == (
    "at 0.6/0.6 m/s: forward 0.30/0.30 m/s, heading drift 0.60/0.60 rad (signed -0.40/-0.40), "
    "touchdowns 3.8/3.8 per s"
  )


def _score(it, score, falls):
  return CheckpointScore(
    iteration=it, env_steps=1000 * it, walk_score=score, falls=falls, single_support=0.5, speeds=()
  )


def test_an_arm_walks_at_its_first_checkpoint_over_the_goal():
  arm = ArmScores(
    name="a",
    stage_dir="x",
    checkpoints=(_score(1, 0.9, 0.2), _score(2, 0.79, 0.0), _score(3, 0.8, 0.1), _score(4, 1, 0)),
  )
  assert arm.first_walk_env_steps == 3000  # 0.9 with 20 % falls and 0.79 do not walk
  assert (
    ArmScores(name="b", stage_dir="x", checkpoints=(_score(1, 0.5, 0),)).first_walk_env_steps
    is None
  )


@pytest.mark.parametrize(
  ("changes", "message"),
  [
    ({"arm": []}, "give at least one --arm NAME=STAGE_DIR"),
    ({"arm": ["nodir"]}, "--arm must be NAME=STAGE_DIR, got 'nodir'"),
    ({"arm": ["a=/nonexistent/dir"]}, "--arm a: /nonexistent/dir is not a directory"),
    ({"every": 0}, "--every and --robots must be >= 1"),
    ({"duration": 0.0}, "--duration must be > 0"),
  ],
)
def test_bad_walk_options_are_refused(tmp_path, changes, message):
  args = BenchWalkArgs(arm=[f"a={tmp_path}"])
  for key, value in changes.items():
    setattr(args, key, value)
  with pytest.raises(FastStairInputError, match=message):
    check_walk_args(args)


def test_the_result_file_reads_back(tmp_path):
  from faststair.bench.walk import SpeedScore, WalkResult
  from faststair.utils.io import write_json_atomic

  speeds = (
    SpeedScore(
      speed=0.3,
      distance_ratio=0.9,
      falls=0.0,
      single_support=0.4,
      forward_speed=0.28,
      heading_drift=0.1,
      heading_turn=-0.1,
      touchdowns_per_s=2.5,
    ),
  )
  score = CheckpointScore(
    iteration=40, env_steps=491520, walk_score=0.9, falls=0.0, single_support=0.4, speeds=speeds
  )
  result = WalkResult(
    speeds=(0.3,),
    robots_per_speed=16,
    duration_s=10.0,
    engine="mujoco",
    arms=(ArmScores(name="combo", stage_dir="runs/x", checkpoints=(score,)),),
  )
  path = tmp_path / "walk.json"
  write_json_atomic(path, result.to_json())
  back = WalkResult.read(path)
  assert back == result and back.arms[0].first_walk_env_steps == 491520
  # A result written before the diagnostics reads, with NaN for them.
  old = result.to_json()
  for key in ("forward_speed", "heading_drift", "heading_turn", "touchdowns_per_s"):
    del old["arms"][0]["checkpoints"][0]["speeds"][0][key]
  path.write_text(json.dumps(old))
  (before,) = WalkResult.read(path).arms[0].checkpoints[0].speeds
  assert before.distance_ratio == 0.9 and math.isnan(before.heading_drift)
  path.write_text('{"speeds": [0.3]}')
  with pytest.raises(FastStairInputError, match="walk.json"):
    WalkResult.read(path)


def test_the_default_pose_policy_tips_without_a_step(zero_policy):
  """The real protocol on the CPU engine, 1 s: the default-pose policy (zero actions) does not
  step (no single support; the spawn's first landing of each sole is no touchdown) nor turn
  (0.08 rad of heading as it tips).
  mjlab's G1 does not hold that pose under its PD gains: it tips forward and falls at
  ~1.5 s, so its base does move forward, and the diagnostics agree on how far."""
  from faststair.bench.walk import score_checkpoint

  checkpoint, _ = zero_policy
  args = BenchWalkArgs(arm=[f"zero={checkpoint.parent}"], robots=1, duration=1.0, engine="mujoco")
  score = score_checkpoint(checkpoint, args, iteration=0, env_steps=0)
  assert len(score.speeds) == 3 and score.falls == 0.0
  for s in score.speeds:
    assert s.single_support == 0.0 and s.touchdowns_per_s == 0.0 and s.heading_drift < 0.2
    assert abs(s.heading_turn) <= s.heading_drift
    progress = s.distance_ratio * s.speed * 1.0  # [m] (uncapped here: < 0.9 m)
    assert 0.05 < progress < 0.6 and 0.5 * progress < s.forward_speed * 1.0 < 2.0 * progress
