"""PPO (rsl_rl through mjlab) configuration of the stair task."""

from __future__ import annotations

from mjlab.rl import RslRlModelCfg, RslRlOnPolicyRunnerCfg, RslRlPpoAlgorithmCfg

from faststair.tasks.stages import Stage


def stairs_ppo_cfg(stage: Stage = "pretrain", robot: str = "g1") -> RslRlOnPolicyRunnerCfg:
  """Asymmetric actor-critic PPO: the actor reads the deployable group, the critic the
  privileged one (mjlab's default ``obs_groups``). Networks as mjlab's G1 velocity task."""
  return RslRlOnPolicyRunnerCfg(
    actor=RslRlModelCfg(
      hidden_dims=(512, 256, 128),
      activation="elu",
      obs_normalization=True,
      distribution_cfg={
        "class_name": "GaussianDistribution",
        "init_std": 1.0,
        "std_type": "scalar",
      },
    ),
    critic=RslRlModelCfg(hidden_dims=(512, 256, 128), activation="elu", obs_normalization=True),
    algorithm=RslRlPpoAlgorithmCfg(
      value_loss_coef=1.0,
      use_clipped_value_loss=True,
      clip_param=0.2,
      entropy_coef=0.01,
      num_learning_epochs=5,
      num_mini_batches=4,
      learning_rate=1.0e-3,
      schedule="adaptive",
      gamma=0.99,
      lam=0.95,
      desired_kl=0.01,
      max_grad_norm=1.0,
    ),
    experiment_name=f"faststair_{robot}_{stage}",
    logger="tensorboard",
    upload_model=False,
    save_interval=50,
    num_steps_per_env=24,
    max_iterations=20_000,
  )
