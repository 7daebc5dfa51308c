"""The walking protocol's PPO levers: the learning-rate floor, the entropy bonus and the symmetry
extension."""

from __future__ import annotations

import pytest

from faststair.rl.ppo_settings import PpoSettings
from faststair.utils.errors import FastStairInputError


@pytest.mark.parametrize(
  ("settings", "message"),
  [
    (PpoSettings(learning_rate_min=1e-6), "--ppo.learning-rate-min must be in \\[1e-05, 0.01\\]"),
    (PpoSettings(learning_rate_min=1e-4, schedule="fixed"), "needs the adaptive schedule"),
    (PpoSettings(learning_rate_min=1e-4, learning_rate=5e-5), "is below --ppo.learning-rate-min"),
  ],
)
def test_bad_floors_are_refused(settings, message):
  with pytest.raises(FastStairInputError, match=message):
    settings.check()


def test_the_adaptive_schedule_stops_at_the_floor():
  import torch

  from faststair.rl.ppo import FastStairPPO

  class _Alg(FastStairPPO):
    def __init__(self, schedule):  # only what the setter reads
      self.learning_rate_min, self.schedule = 1e-4, schedule

  adaptive = _Alg("adaptive")
  adaptive.learning_rate = max(1e-5, 1.2e-4 / 1.5)  # rsl_rl's own decrease
  assert adaptive.learning_rate == 1e-4
  adaptive.learning_rate = 3e-4
  assert adaptive.learning_rate == 3e-4
  adaptive.learning_rate = 0.0  # a moments-only update
  assert adaptive.learning_rate == 0.0
  fixed = _Alg("fixed")
  fixed.learning_rate = 5e-6
  assert fixed.learning_rate == 5e-6
  del torch


@pytest.mark.parametrize("coef", [-0.01, 1.5, float("nan")])
def test_a_bad_entropy_coefficient_is_named(coef):
  message = f"--ppo.entropy-coef must be in \\[0, 1\\], got {coef}"
  with pytest.raises(FastStairInputError, match=message):
    PpoSettings(entropy_coef=coef).check()


def test_the_entropy_coefficient_reaches_rsl_rl_and_round_trips():
  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.tasks.stages import PRETRAIN

  cfg = stairs_ppo_cfg(PRETRAIN)
  assert cfg.algorithm.entropy_coef == 0.01  # the recipe's, untouched by an unset option
  PpoSettings().apply(cfg)
  assert cfg.algorithm.entropy_coef == 0.01
  settings = PpoSettings(entropy_coef=0.002)
  settings.apply(cfg)
  assert cfg.algorithm.entropy_coef == 0.002
  assert PpoSettings.from_json(settings.to_json()) == settings
  assert PpoSettings.from_json({}) == PpoSettings()  # written before the option: the recipe's
  assert settings.summary() == "entropy_coef=0.002"


def test_bad_symmetry_is_refused():
  with pytest.raises(FastStairInputError, match="--ppo.symmetry must be one of"):
    PpoSettings(symmetry="both").check()


def test_symmetry_trains_through_rsl_rl_with_the_task_mirror(tmp_path):
  """Two PPO iterations with the augmentation: rsl_rl resolves the task's mirror function
  and its update runs on the doubled mini-batches; the resolved agent config records it."""
  from faststair.rl.train import TrainPretrainArgs, train_stage
  from faststair.tasks.stages import PRETRAIN

  train_stage(
    PRETRAIN,
    TrainPretrainArgs(
      num_envs=4,
      iterations=2,
      device="cpu",
      engine="mujoco",
      threads=1,
      run_dir=tmp_path,
      ppo=PpoSettings(symmetry="augmentation", mini_batches=2),
    ),
  )
  agent = (tmp_path / "pretrain" / "params" / "agent.yaml").read_text()
  assert "use_data_augmentation: true" in agent and "use_mirror_loss: false" in agent
  assert "data_augmentation_func: faststair.rl.symmetry:g1_symmetry_augmentation" in agent
  assert (tmp_path / "pretrain" / "model_1.pt").is_file()


def test_the_recipes_floor_is_1e_4_from_scratch_and_a_lower_start_names_it():
  """Stage 1 (trained from scratch) keeps its adaptive step size >= 1e-4, a fine-tuning stage
  rsl_rl's 1e-5; a starting rate below the recipe's floor is refused naming the floor as the
  recipe's, and passes with a floor at or below it."""
  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.tasks.stages import STAGE_SPECS

  assert stairs_ppo_cfg(STAGE_SPECS["pretrain"]).algorithm.learning_rate_min == 1e-4
  assert stairs_ppo_cfg(STAGE_SPECS["expert-low"]).algorithm.learning_rate_min == 1e-5
  floor = r"learning-rate-min 0.0001 \(the recipe's floor\) is above .* 5e-05"
  with pytest.raises(FastStairInputError, match=floor):
    PpoSettings(learning_rate=5e-5).apply(stairs_ppo_cfg(STAGE_SPECS["pretrain"]))
  cfg = PpoSettings(learning_rate=5e-5, learning_rate_min=2e-5).apply(
    stairs_ppo_cfg(STAGE_SPECS["pretrain"])
  )
  assert (cfg.algorithm.learning_rate, cfg.algorithm.learning_rate_min) == (5e-5, 2e-5)
