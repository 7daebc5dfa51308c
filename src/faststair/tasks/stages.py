"""The three training stages as one table: paper Table I's reward weights and the command bands.

Read a row against the paper: ``TABLE_I["foothold"] == (0.6, 0.5, 0.4)`` is "Foothold: 0.6 /
0.5 / 0.4" for stage 1 (pre-training), 2 (speed experts) and 3 (LoRA fine-tuning). Signs are
the paper's (penalties negative); the reward functions themselves return positive kernels.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from faststair.utils.errors import FastStairInputError

Stage = Literal["pretrain", "expert-low", "expert-high", "lora", "baseline", "stage1-only", "amp"]
STAGES: tuple[Stage, ...] = ("pretrain", "expert-low", "expert-high", "lora")
"""FastStair's three stages, in pipeline order."""
BASELINES: tuple[Stage, ...] = ("baseline", "stage1-only", "amp")
"""The paper's comparison policies (Sec. IV-E), trained with the same command."""

# reward term -> (stage 1, stage 2, stage 3) weights, in the paper's row order.
TABLE_I: dict[str, tuple[float, float, float]] = {
  "track_linear_velocity": (1.0, 1.35, 1.1),
  "base_height_wrt_feet": (0.4, 0.3, 0.4),
  "action_smoothness": (-2.5e-3, -2e-3, -2e-3),
  "joint_acc_l2": (-5e-7, -4e-7, -4e-7),
  "joint_torques_l2": (-4e-7, -3e-7, -3e-7),
  "torque_rate_l2": (-1.5e-7, -2e-8, -2e-8),
  "joint_power": (-2.5e-7, -2e-7, -2e-7),
  "base_lin_acc_l2": (-2e-3, -1.5e-3, -1.5e-3),
  "projected_gravity_l2": (-0.15, -0.1, -0.1),
  "feet_stumble": (-1.5, -1.5, -2.0),
  "foothold": (0.6, 0.5, 0.4),
}


@dataclass(kw_only=True, frozen=True)
class StageSpec:
  """What distinguishes one training stage from another."""

  name: Stage
  """Stage name; also the run sub-directory ``RUN_DIR/<name>/``."""
  table_column: int
  """0, 1 or 2: which column of `TABLE_I` sets the reward weights."""
  lin_vel_x: tuple[float, float]
  """Commanded forward-velocity band [m/s]."""
  init_from: tuple[Stage, ...]
  """Stages whose checkpoints initialise this one."""
  foothold_guidance: bool = True
  """False: no foothold reward and no planner target in the critic (the unguided baseline)."""
  double_actor: bool = False
  """Actor with twice an expert's parameters (the paper's baseline and ablation)."""
  fuses_experts: bool = False
  """The actor is the dual-expert LoRA network built from the `init_from` experts (stage 3);
  otherwise one MLP."""
  style_from_motions: bool = False
  """An AMP style reward from reference motion clips is mixed into the task reward (the AMP
  baseline: `faststair.rl.amp_ppo`); the env then has an ``amp`` observation group."""

  def weights(self) -> dict[str, float]:
    """Table I's weights for this stage (foothold 0 without guidance)."""
    w = {term: row[self.table_column] for term, row in TABLE_I.items()}
    if not self.foothold_guidance:
      w["foothold"] = 0.0
    return w


# Stage 1's band is ours: the paper does not state it. [-0.3, 1.0] m/s covers the whole low
# expert band and the start of the high one, so the safety-first policy meets running speeds
# on stairs before the experts specialise, without the mode collapse the paper reports for
# training one policy on the full [-0.3, 1.6] m/s.
PRETRAIN = StageSpec(name="pretrain", table_column=0, lin_vel_x=(-0.3, 1.0), init_from=())
"""Stage 1: the safety-first base policy."""
EXPERT_LOW = StageSpec(
  name="expert-low", table_column=1, lin_vel_x=(-0.3, 0.8), init_from=("pretrain",)
)
"""Stage 2's low-speed expert."""
EXPERT_HIGH = StageSpec(
  name="expert-high", table_column=1, lin_vel_x=(0.8, 1.6), init_from=("pretrain",)
)
"""Stage 2's high-speed expert."""
LORA = StageSpec(
  name="lora",
  table_column=2,
  lin_vel_x=(-0.3, 1.6),
  init_from=("expert-low", "expert-high"),
  fuses_experts=True,
)
"""Stage 3: both experts fused by LoRA behind the rule switch."""
# Sec. IV-E: "Baseline", end-to-end RL without foothold guidance, and "Pre-trained", stage 1
# only (named `stage1-only` here, apart from stage 1's `pretrain`); both one policy with twice
# an expert's parameters over the full speed range, with stage 1's weights (the baseline
# without the foothold term).
BASELINE = StageSpec(
  name="baseline",
  table_column=0,
  lin_vel_x=(-0.3, 1.6),
  init_from=(),
  foothold_guidance=False,
  double_actor=True,
)
"""Sec. IV-E's unguided Baseline; the AMP baseline is it plus the style reward."""
STAGE1_ONLY = StageSpec(
  name="stage1-only", table_column=0, lin_vel_x=(-0.3, 1.6), init_from=(), double_actor=True
)
"""Sec. IV-E's "Pre-trained" policy: stage 1's task only, over the full speed range."""
# Sec. IV-E: "AMP", exploration guided by retargeted human motions instead of the planner:
# the Baseline's task (no foothold term, no planner target, the same capacity and command)
# with the AMP style reward of Peng et al. 2021 from the clips.
AMP = replace(BASELINE, name="amp", style_from_motions=True)
"""Sec. IV-E's AMP baseline."""

STAGE_SPECS: dict[Stage, StageSpec] = {
  s.name: s for s in (PRETRAIN, EXPERT_LOW, EXPERT_HIGH, LORA, BASELINE, STAGE1_ONLY, AMP)
}
"""Every stage's spec by name (`stage_spec` resolves a name given by a user or a file)."""

LIN_VEL_Y = (-0.3, 0.3)
"""Lateral command band for every stage [m/s] (paper Sec. IV-B)."""
ANG_VEL_Z = (-1.0, 1.0)
"""Yaw-rate command band for every stage [rad/s] (paper Sec. IV-B)."""
COMMAND_RESAMPLE_S = 10.0
"""Commands are resampled every 10 s (paper Sec. IV-B)."""
LORA_SWITCH_VX = 0.8
"""The rule switch: the high-speed branch acts when the commanded v_x > 0.8 m/s."""
LORA_RANK, LORA_ALPHA = 8, 16.0
"""The paper's LoRA hyper-parameters of stage 3 (Sec. IV-B: alpha = 16, rank 8)."""


LEGACY_STAGES: dict[str, Stage] = {"pretrained": "stage1-only"}
"""Stage names of earlier versions -> today's (the ablation was renamed: ``pretrained`` and
stage 1 ``pretrain`` differed by one letter)."""


def canonical_stage(stage: str) -> str:
  """`stage`, or today's name of a renamed one (`LEGACY_STAGES`)."""
  return LEGACY_STAGES.get(stage, stage)


def recorded_stage(stage: str) -> StageSpec:
  """The spec of a stage name a file records (a contract, an export's metadata): a renamed
  stage by today's name (a user's option gets `stage_spec`, which names the new name)."""
  return stage_spec(canonical_stage(stage))


def stage_spec(stage: str) -> StageSpec:
  """The spec of `stage`, or a `FastStairInputError` that lists the stages."""
  if stage not in STAGE_SPECS:
    renamed = f" (renamed {LEGACY_STAGES[stage]!r})" if stage in LEGACY_STAGES else ""
    raise FastStairInputError(
      f"unknown stage {stage!r}{renamed}; the stages are {list(STAGES + BASELINES)}"
    )
  return STAGE_SPECS[stage]  # type: ignore[index]


MAX_GAIT_CONTACT_WEIGHT = 10.0
"""Largest `--gait-contact-weight` taken: Table I's strongest positive weight is ~1."""


def check_gait_contact_weight(weight: float, option: str = "--gait-contact-weight") -> float:
  """`weight` of the gait-contact reward (`stairs_env_cfg.add_gait_contact_reward`) if it lies
  in [0, MAX_GAIT_CONTACT_WEIGHT]; else a `FastStairInputError` naming `option` and the value."""
  if not 0.0 <= weight <= MAX_GAIT_CONTACT_WEIGHT:
    raise FastStairInputError(f"{option} must be in [0, {MAX_GAIT_CONTACT_WEIGHT:g}], got {weight}")
  return weight


def check_disturbance_scale(scale: float, option: str = "--disturbance-scale") -> float:
  """`scale` of the training's disturbances (`stairs_env_cfg.scale_disturbances`) if it lies in
  [0, 1]; else a `FastStairInputError` naming `option` and the value (NaN included)."""
  if not 0.0 <= scale <= 1.0:
    raise FastStairInputError(f"{option} must be in [0, 1], got {scale}")
  return scale
