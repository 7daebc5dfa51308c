"""Network sizes per stage, and the baselines' task differences."""

import pytest

from faststair.rl.ppo_cfg import DOUBLE_HIDDEN, EXPERT_HIDDEN, stairs_ppo_cfg
from faststair.robots import robot_spec
from faststair.tasks.stages import BASELINE, EXPERT_HIGH, EXPERT_LOW, LORA, PRETRAIN, STAGE1_ONLY
from faststair.tasks.stairs_env_cfg import stairs_env_cfg


def mlp_params(inp, hidden, out):
  dims = (inp, *hidden, out)
  return sum(a * b + b for a, b in zip(dims[:-1], dims[1:], strict=True))


def test_baselines_have_twice_an_experts_parameters():
  g1_obs, g1_act = 1023, 29
  ratio = mlp_params(g1_obs, DOUBLE_HIDDEN, g1_act) / mlp_params(g1_obs, EXPERT_HIDDEN, g1_act)
  assert 1.9 < ratio < 2.1
  assert stairs_ppo_cfg(BASELINE).actor.hidden_dims == DOUBLE_HIDDEN
  assert stairs_ppo_cfg(STAGE1_ONLY).actor.hidden_dims == DOUBLE_HIDDEN
  assert stairs_ppo_cfg(EXPERT_LOW).actor.hidden_dims == EXPERT_HIDDEN


def test_baseline_task_has_no_foothold_guidance():
  g1 = robot_spec("g1")
  base, pre = stairs_env_cfg(g1, BASELINE), stairs_env_cfg(g1, STAGE1_ONLY)
  assert base.rewards["foothold"].weight == 0.0 and pre.rewards["foothold"].weight == 0.6
  assert "foothold_target" not in base.observations["critic"].terms
  assert "foothold_target" in pre.observations["critic"].terms
  assert base.commands["twist"].ranges.lin_vel_x == (-0.3, 1.6)


def test_lora_stage_names_its_models_so_rsl_rl_and_mjlab_play_rebuild_them():
  from rsl_rl.utils import resolve_callable

  from faststair.rl.lora import DualExpertCritic, DualExpertModel

  cfg = stairs_ppo_cfg(LORA)
  assert resolve_callable(cfg.actor.class_name) is DualExpertModel
  assert resolve_callable(cfg.critic.class_name) is DualExpertCritic
  assert stairs_ppo_cfg(PRETRAIN).actor.class_name == "MLPModel"
  # Every stage's algorithm is FastStair's PPO (a compact resume needs its refill_moments).
  from faststair.rl.ppo import FastStairPPO

  for spec in (PRETRAIN, EXPERT_HIGH, LORA):
    assert resolve_callable(stairs_ppo_cfg(spec).algorithm.class_name) is FastStairPPO


def test_rollout_and_discount_horizons_are_kept_in_seconds_at_100_hz():
  at_50, at_100 = stairs_ppo_cfg(PRETRAIN, control_dt=0.02), stairs_ppo_cfg(control_dt=0.01)
  assert (at_50.num_steps_per_env, at_100.num_steps_per_env) == (24, 48)
  # The discount over one second: 0.99^50 at 50 Hz, the same product at 100 Hz.
  assert at_100.algorithm.gamma**100 == pytest.approx(at_50.algorithm.gamma**50)
  assert at_100.algorithm.lam**100 == pytest.approx(at_50.algorithm.lam**50)


def test_ppo_settings_change_only_what_they_name():
  from faststair.rl.ppo_settings import PpoSettings

  recipe = stairs_ppo_cfg(PRETRAIN)
  cfg = PpoSettings(rollout_steps=48, epochs=3, desired_kl=0.02).apply(stairs_ppo_cfg(PRETRAIN))
  assert (cfg.num_steps_per_env, cfg.algorithm.num_learning_epochs) == (48, 3)
  assert cfg.algorithm.desired_kl == 0.02 and cfg.algorithm.schedule == "adaptive"
  assert cfg.algorithm.num_mini_batches == recipe.algorithm.num_mini_batches == 4
  assert cfg.algorithm.learning_rate == recipe.algorithm.learning_rate == 1e-3
  fixed = PpoSettings(schedule="fixed", learning_rate=3e-4).apply(stairs_ppo_cfg(PRETRAIN))
  # A fixed rate: no KL target for rsl_rl to adapt to (it would skip its KL estimate).
  assert (fixed.algorithm.schedule, fixed.algorithm.learning_rate) == ("fixed", 3e-4)
  assert fixed.algorithm.desired_kl is None
  assert PpoSettings().apply(stairs_ppo_cfg(PRETRAIN)) == recipe


def test_ppo_settings_round_trip_and_refuse_bad_values():
  from faststair.rl.ppo_settings import PpoSettings
  from faststair.utils.errors import FastStairInputError
  from faststair.utils.fields import FieldError

  s = PpoSettings(mini_batches=2, learning_rate=2e-4, schedule="fixed")
  assert PpoSettings.from_json(s.to_json()) == s
  assert s.summary() == "mini_batches=2, learning_rate=0.0002, schedule=fixed"
  assert PpoSettings().summary() == "recipe"
  for bad, match in (
    (PpoSettings(epochs=0), r"--ppo.epochs must be an integer >= 1, got 0"),
    (
      PpoSettings(learning_rate=0.0, schedule="fixed"),
      r"--ppo.learning-rate must be in \(0, 1\], got 0.0",
    ),
    (PpoSettings(desired_kl=float("nan")), r"--ppo.desired-kl must be in \(0, 1\], got nan"),
    (PpoSettings(schedule="fixed", desired_kl=0.02), "needs the adaptive schedule"),
  ):
    with pytest.raises(FastStairInputError, match=match):
      bad.check()
  # The adaptive schedule's bounds are rsl_rl's; a fixed rate may lie outside them.
  with pytest.raises(FastStairInputError, match=r"in \[1e-05, 0.01\] under the adaptive sch"):
    PpoSettings(learning_rate=0.05).check()
  PpoSettings(learning_rate=0.05, schedule="fixed").check()
  # Against the resolved rollout: 2 envs x 24 steps are 48 samples (x 48 at Oli's 100 Hz: 96).
  with pytest.raises(FastStairInputError, match=r"mini-batches 50 is more than a rollout's 48 s"):
    PpoSettings(mini_batches=50).apply(stairs_ppo_cfg(PRETRAIN), num_envs=2)
  oli = stairs_ppo_cfg(PRETRAIN, "oli", control_dt=0.01)
  assert PpoSettings(mini_batches=50).apply(oli, num_envs=2).algorithm.num_mini_batches == 50
  with pytest.raises(FieldError, match="ppo.epochs must be an integer >= 1, got 0"):
    PpoSettings.from_json({"epochs": 0})
  with pytest.raises(FieldError, match=r"ppo has unknown fields \['lr'\]"):
    PpoSettings.from_json({"lr": 1e-3})
