"""Network sizes per stage, and the baselines' task differences."""

from faststair.rl.ppo_cfg import DOUBLE_HIDDEN, EXPERT_HIDDEN, stairs_ppo_cfg
from faststair.robots import robot_spec
from faststair.tasks.stairs_env_cfg import stairs_env_cfg


def mlp_params(inp, hidden, out):
  dims = (inp, *hidden, out)
  return sum(a * b + b for a, b in zip(dims[:-1], dims[1:], strict=True))


def test_baselines_have_twice_an_experts_parameters():
  g1_obs, g1_act = 1023, 29
  ratio = mlp_params(g1_obs, DOUBLE_HIDDEN, g1_act) / mlp_params(g1_obs, EXPERT_HIDDEN, g1_act)
  assert 1.9 < ratio < 2.1
  assert stairs_ppo_cfg("baseline").actor.hidden_dims == DOUBLE_HIDDEN
  assert stairs_ppo_cfg("pretrained").actor.hidden_dims == DOUBLE_HIDDEN
  assert stairs_ppo_cfg("expert-low").actor.hidden_dims == EXPERT_HIDDEN


def test_baseline_task_has_no_foothold_guidance():
  g1 = robot_spec("g1")
  base, pre = stairs_env_cfg(g1, "baseline"), stairs_env_cfg(g1, "pretrained")
  assert base.rewards["foothold"].weight == 0.0 and pre.rewards["foothold"].weight == 0.6
  assert "foothold_target" not in base.observations["critic"].terms
  assert "foothold_target" in pre.observations["critic"].terms
  assert base.commands["twist"].ranges.lin_vel_x == (-0.3, 1.6)


def test_lora_stage_names_its_models_so_rsl_rl_and_mjlab_play_rebuild_them():
  from rsl_rl.utils import resolve_callable

  from faststair.rl.lora import DualExpertCritic, DualExpertModel

  cfg = stairs_ppo_cfg("lora")
  assert resolve_callable(cfg.actor.class_name) is DualExpertModel
  assert resolve_callable(cfg.critic.class_name) is DualExpertCritic
  assert stairs_ppo_cfg("pretrain").actor.class_name == "MLPModel"
