"""The walking protocol's scores, by hand, and its bad input."""

from __future__ import annotations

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

  speeds = (SpeedScore(speed=0.3, distance_ratio=0.9, falls=0.0, single_support=0.4),)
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
  path.write_text('{"speeds": [0.3]}')
  with pytest.raises(FastStairInputError, match="walk.json"):
    WalkResult.read(path)
