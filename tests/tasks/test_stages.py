"""The stage table against the paper's Table I and Sec. III-B/IV-B: what each stage's env cfg
is built with, and the structure of the table and the pipeline (not the table's own literals)."""

import pytest

from faststair.tasks.stages import (
  BASELINES,
  LORA_SWITCH_VX,
  STAGE_SPECS,
  STAGES,
  TABLE_I,
  stage_spec,
)


@pytest.fixture(scope="module")
def env_cfgs():
  """Stage name -> the G1's stair-task env cfg for that stage (configs only, no simulation)."""
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  robot = robot_spec("g1")
  return {stage: stairs_env_cfg(robot, spec) for stage, spec in STAGE_SPECS.items()}


def _depth(stage: str) -> int:
  """0 for a stage trained from scratch, else one more than its deepest init stage."""
  return max((1 + _depth(s) for s in stage_spec(stage).init_from), default=0)


def test_every_stage_is_named_and_ordered():
  assert set(STAGES) | set(BASELINES) == set(STAGE_SPECS) and not set(STAGES) & set(BASELINES)
  for name, spec in STAGE_SPECS.items():
    assert spec.name == name
  # A stage initialises from stages that come earlier in the pipeline (which trains in order);
  # the baselines start from scratch.
  for i, stage in enumerate(STAGES):
    assert set(stage_spec(stage).init_from) <= set(STAGES[:i]), stage
  assert all(stage_spec(b).init_from == () for b in BASELINES)
  assert stage_spec(STAGES[-1]).init_from == ("expert-low", "expert-high")


def test_table_column_is_the_stage_of_the_paper():
  """Stage 1 trains from scratch, stage 2 from stage 1, stage 3 from stage 2: the column of
  Table I a stage reads is its depth in the init chain (the baselines: stage 1's)."""
  for name, spec in STAGE_SPECS.items():
    assert spec.table_column == _depth(name), name
  assert sorted({stage_spec(s).table_column for s in STAGES}) == [0, 1, 2]


def test_each_env_cfg_has_its_stages_table_i_weights(env_cfgs):
  for stage, cfg in env_cfgs.items():
    spec = stage_spec(stage)
    for term, row in TABLE_I.items():
      want = row[spec.table_column] if spec.foothold_guidance or term != "foothold" else 0.0
      assert cfg.rewards[term].weight == want, (stage, term)


def test_penalties_are_negative_and_kernels_positive(env_cfgs):
  """Table I's exponential kernels are rewards (> 0), its norms and counts penalties (< 0), in
  every column, and the env cfg's term of that name is that kind of function."""
  cfg = env_cfgs["pretrain"]
  for term, row in TABLE_I.items():
    kernel = cfg.rewards[term].func.__name__.endswith("_exp")
    assert all((w > 0) if kernel else (w < 0) for w in row), term
  kernels = {t for t in TABLE_I if cfg.rewards[t].func.__name__.endswith("_exp")}
  assert kernels == {"track_linear_velocity", "base_height_wrt_feet", "foothold"}


def test_post_training_trades_foothold_for_tracking():
  """Sec. III-B-5: the experts raise velocity tracking and lower the foothold weight; both
  experts share one column."""
  pre, low, high = (stage_spec(s).weights() for s in ("pretrain", "expert-low", "expert-high"))
  assert low["track_linear_velocity"] > pre["track_linear_velocity"]
  assert low["foothold"] < pre["foothold"]
  assert low == high


def test_baseline_has_no_foothold_guidance(env_cfgs):
  """Sec. IV-E: the baseline is trained without the foothold term and its critic does not see
  the planner's target; the stage-1-only ablation keeps both. Every stage's actor is the same
  deployable layout."""
  guided = env_cfgs["pretrain"]
  for stage, cfg in env_cfgs.items():
    critic, actor = cfg.observations["critic"].terms, cfg.observations["actor"].terms
    assert list(actor) == list(guided.observations["actor"].terms), stage
    if stage_spec(stage).foothold_guidance:
      assert list(critic) == list(guided.observations["critic"].terms), stage
      assert cfg.rewards["foothold"].weight > 0, stage
    else:
      assert set(guided.observations["critic"].terms) - set(critic) == {"foothold_target"}
      assert cfg.rewards["foothold"].weight == 0.0
  assert [s for s in STAGE_SPECS if not stage_spec(s).foothold_guidance] == ["baseline", "amp"]
  assert all(stage_spec(b).double_actor for b in BASELINES)
  assert not any(stage_spec(s).double_actor for s in STAGES)


def test_expert_bands_meet_at_the_lora_switch(env_cfgs):
  """Sec. IV-B: the low expert covers [-0.3, 0.8] m/s, the high one [0.8, 1.6]; they meet where
  the fused policy switches branch, and together span the full band the LoRA stage and the
  baselines train on. Each env cfg commands its stage's band."""
  low, high, lora = (stage_spec(s).lin_vel_x for s in ("expert-low", "expert-high", "lora"))
  assert (low, high) == ((-0.3, 0.8), (0.8, 1.6))
  assert low[1] == LORA_SWITCH_VX == high[0]
  assert lora == (low[0], high[1])
  assert all(stage_spec(b).lin_vel_x == lora for b in BASELINES)
  # Stage 1's band covers the low expert's, so the experts start from a policy that knows it.
  pre = stage_spec("pretrain").lin_vel_x
  assert pre[0] <= low[0] and pre[1] >= low[1]
  for stage, cfg in env_cfgs.items():
    assert cfg.commands["twist"].ranges.lin_vel_x == stage_spec(stage).lin_vel_x, stage


def test_unknown_stage_lists_the_stages():
  with pytest.raises(ValueError, match=r"unknown stage 'expert'; the stages are \['pretrain'"):
    stage_spec("expert")
