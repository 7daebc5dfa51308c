"""PPO (rsl_rl through mjlab) configuration of the stair task."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from mjlab.rl import RslRlModelCfg, RslRlOnPolicyRunnerCfg, RslRlPpoAlgorithmCfg

from faststair.rl.precision import Precision
from faststair.tasks.stages import PRETRAIN, StageSpec

EXPERT_HIDDEN = (512, 256, 128)
"""Hidden layers of an expert (and of the stage-1 policy): mjlab's G1 velocity networks."""
DOUBLE_HIDDEN = (1024, 256, 128)
"""Hidden layers of the baselines: ~twice an expert's parameters for the G1's 1023-dim
observation (the first layer dominates the count; see tests/rl/test_ppo_cfg.py)."""


ACTION_DISTRIBUTION = {"class_name": "GaussianDistribution", "init_std": 1.0, "std_type": "scalar"}
"""Every FastStair actor's action distribution: rsl_rl's Gaussian, one learned std per action
(recorded in each checkpoint's contract; version-1 contracts did not record it)."""
ACTIVATION = "elu"
"""Hidden-layer activation of every actor and critic (mjlab's G1 velocity networks')."""


@dataclass(kw_only=True)
class FastStairPpoAlgorithmCfg(RslRlPpoAlgorithmCfg):
  """mjlab's PPO settings plus the one `FastStairPPO` adds."""

  update_precision: Precision = "fp32"
  """fp32, or bf16: the update's matrix products in bfloat16 under autocast, the losses, the
  ratio, the KL and the weights in fp32 (docs/learning.md gives the measurements); the run's
  ``--update-precision`` as resolved on its device (auto is never written here)."""
  learning_rate_min: float = 1e-5
  """The adaptive schedule's lowest step size (rsl_rl's own floor: 1e-5; `stairs_ppo_cfg`
  sets the recipe's)."""
  symmetry_cfg: dict | None = None
  """rsl_rl's symmetry extension (``data_augmentation_func``, ``use_data_augmentation``,
  ``use_mirror_loss``, ``mirror_loss_coeff``), set by ``--ppo.symmetry``; None: off."""


@dataclass(kw_only=True)
class FastStairAmpAlgorithmCfg(FastStairPpoAlgorithmCfg):
  """The AMP baseline's PPO settings: `FastStairPpoAlgorithmCfg` plus the clips and the
  discriminator (`faststair.rl.amp_ppo.AmpSettings.to_dict`)."""

  amp_cfg: dict


REFERENCE_CONTROL_DT = 0.02
"""The policy period [s] the PPO settings below were tuned at (mjlab's G1, 50 Hz)."""
REFERENCE_ROLLOUT_STEPS = 24
"""Env steps per env per iteration at `REFERENCE_CONTROL_DT` (0.48 s)."""


def stairs_ppo_cfg(
  spec: StageSpec = PRETRAIN, robot: str = "g1", control_dt: float = REFERENCE_CONTROL_DT
) -> RslRlOnPolicyRunnerCfg:
  """The PPO config of the stage `spec`: asymmetric actor-critic PPO, the actor on the
  deployable group, the critic on the privileged one (mjlab's default ``obs_groups``). At
  another control period (Oli's 100 Hz) the rollout length and the discounts keep their
  horizons in seconds: steps per rollout 24 x 0.02 / dt, gamma^(dt / 0.02), lambda likewise
  (0.99 per 20 ms is a ~2 s horizon, at 100 Hz 0.99 per step would halve it). The four
  mini-batches stay four, so at 100 Hz each holds twice the samples: as many gradient steps
  per iteration, half as many per second of experience."""
  from faststair.rl.lora import DualExpertCritic, DualExpertModel, class_path
  from faststair.rl.ppo import FastStairPPO

  ratio = control_dt / REFERENCE_CONTROL_DT
  hidden = DOUBLE_HIDDEN if spec.double_actor else EXPERT_HIDDEN
  cfg = RslRlOnPolicyRunnerCfg(
    actor=RslRlModelCfg(
      hidden_dims=hidden,
      activation=ACTIVATION,
      obs_normalization=True,
      distribution_cfg=dict(ACTION_DISTRIBUTION),
    ),
    critic=RslRlModelCfg(hidden_dims=EXPERT_HIDDEN, activation=ACTIVATION, obs_normalization=True),
    algorithm=FastStairPpoAlgorithmCfg(
      class_name=class_path(FastStairPPO),
      value_loss_coef=1.0,
      use_clipped_value_loss=True,
      clip_param=0.2,
      # Fine-tuning stages start from a trained policy: less entropy bonus and a smaller step.
      entropy_coef=0.01 if not spec.init_from else 0.005,
      num_learning_epochs=5,
      num_mini_batches=4,
      learning_rate=1.0e-3 if not spec.init_from else 3.0e-4,
      # A stage trained from scratch keeps its step size >= 1e-4: at rsl_rl's 1e-5 floor the
      # adaptive schedule held stage 1 at 3-5e-5 from iteration 200 on, and the policy froze
      # standing (docs/learning.md, the walking protocol's exploration lever).
      learning_rate_min=1.0e-4 if not spec.init_from else 1.0e-5,
      schedule="adaptive",
      gamma=0.99**ratio,
      lam=0.95**ratio,
      desired_kl=0.01,
      max_grad_norm=1.0,
    ),
    experiment_name=f"faststair_{robot}_{spec.name}",
    logger="tensorboard",
    upload_model=False,
    save_interval=50,
    num_steps_per_env=round(REFERENCE_ROLLOUT_STEPS / ratio),
    max_iterations=20_000,
  )
  if spec.style_from_motions:
    from faststair.rl.amp_ppo import AmpSettings, FastStairAmpPPO

    cfg.algorithm = FastStairAmpAlgorithmCfg(
      **{**asdict(cfg.algorithm), "class_name": class_path(FastStairAmpPPO)},
      amp_cfg=AmpSettings().to_dict(),
    )
  if spec.fuses_experts:
    # The dual-expert models' defaults are the paper's: LoRA alpha 16, rank 8, switch on the
    # first observation column (the commanded v_x) at 0.8 m/s.
    cfg.actor.class_name = class_path(DualExpertModel)
    cfg.critic.class_name = class_path(DualExpertCritic)
  return cfg


def shrink_actor_output(actor, gain: float) -> None:
  """Scale the last linear layer of `actor` (an rsl_rl MLP model) by `gain` and zero its bias,
  in place: with a small gain (0.01) a fresh policy starts at the default pose, the "small
  policy output layer" of Andrychowicz et al. 2021 (What matters in on-policy RL), instead of a
  random posture that knocks the robot over (docs/learning.md)."""
  import torch

  last = [m for m in actor.mlp.modules() if isinstance(m, torch.nn.Linear)][-1]
  with torch.no_grad():
    last.weight.mul_(gain)
    last.bias.zero_()
