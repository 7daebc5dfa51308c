"""PPO settings a run may change (`PpoSettings`): light, so the CLI's help imports no mjlab."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Literal

from faststair.utils.errors import FastStairInputError
from faststair.utils.fields import FieldError, Fields

if TYPE_CHECKING:
  from mjlab.rl import RslRlOnPolicyRunnerCfg

Schedule = Literal["adaptive", "fixed"]
SCHEDULES: tuple[Schedule, ...] = ("adaptive", "fixed")
Symmetry = Literal["augmentation", "mirror-loss"]
SYMMETRY_MODES: tuple[Symmetry, ...] = ("augmentation", "mirror-loss")
SYMMETRY_FUNC = "faststair.rl.symmetry:g1_symmetry_augmentation"
"""rsl_rl's ``data_augmentation_func`` for the stair task: the left-right mirror of its
observations and actions (`faststair.rl.symmetry`)."""
ADAPTIVE_LR_BOUNDS = (1e-5, 1e-2)
"""rsl_rl's adaptive schedule clamps the learning rate to these at its first adjustment."""


@dataclass(kw_only=True, frozen=True)
class PpoSettings:
  """PPO settings a run may change, each None for the recipe's (`stairs_ppo_cfg`). Run options,
  not part of the policy: a resume may change them. ``params/agent.yaml`` records the settings
  a run started with; the learning rate in force at each iteration is progress.csv's.
  docs/learning.md gives the sweep the CPU recipe's values come from."""

  rollout_steps: int | None = None
  """Env steps each env collects per iteration (the recipe: 24 at 50 Hz, 0.48 s)."""
  mini_batches: int | None = None
  """Mini-batches per epoch (the recipe: 4)."""
  epochs: int | None = None
  """Passes over each rollout (the recipe: 5)."""
  learning_rate: float | None = None
  """Adam's step size. Given, every run starts at it, a resume included (with the adaptive
  schedule each chunk then restarts the adaptation there); unset, a resume continues at the rate
  its checkpoint recorded (the recipe: 1e-3 fresh, 3e-4 fine-tuning). The adaptive schedule
  keeps it in [1e-5, 1e-2] (rsl_rl's bounds), so only a fixed one takes values outside."""
  desired_kl: float | None = None
  """The adaptive schedule's KL target per mini-batch step (the recipe: 0.01): the rate is
  divided by 1.5 above twice it and multiplied by 1.5 below half of it, within [1e-5, 1e-2]."""
  schedule: Schedule | None = None
  """adaptive (the recipe) or fixed: the learning rate stays where the run starts it (the
  given one, else a resume's recorded one)."""
  learning_rate_min: float | None = None
  """The adaptive schedule's lowest step size, in [1e-5, 1e-2] (the recipe: 1e-4 for a stage
  trained from scratch, which keeps it from freezing at the schedule's low end; rsl_rl's 1e-5
  for a fine-tuning one)."""
  entropy_coef: float | None = None
  """Weight of the entropy bonus in PPO's loss, in [0, 1] (the recipe: 0.01 from scratch, 0.005
  fine-tuning): the pull that holds the action std up where the advantages do not set it."""
  symmetry: Symmetry | None = None
  """rsl_rl's left-right symmetry with the task's mirror (`faststair.rl.symmetry`):
  augmentation (every mini-batch also holds its mirrored samples: twice the update's work) or
  mirror-loss (a loss on the policy's disagreement with its own mirror); None: off (the
  recipe)."""

  def check(self) -> None:
    """Raise `FastStairInputError` naming the first bad value (before any env is built)."""
    for option, value in (
      ("rollout-steps", self.rollout_steps),
      ("mini-batches", self.mini_batches),
      ("epochs", self.epochs),
    ):
      if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise FastStairInputError(f"--ppo.{option} must be an integer >= 1, got {value!r}")
    if self.symmetry is not None and self.symmetry not in SYMMETRY_MODES:
      raise FastStairInputError(
        f"--ppo.symmetry must be one of {SYMMETRY_MODES}, got {self.symmetry!r}"
      )
    if self.schedule is not None and self.schedule not in SCHEDULES:
      raise FastStairInputError(f"--ppo.schedule must be one of {SCHEDULES}, got {self.schedule!r}")
    if self.schedule == "fixed" and self.desired_kl is not None:
      raise FastStairInputError(
        f"--ppo.desired-kl {self.desired_kl} needs the adaptive schedule, got --ppo.schedule fixed"
      )
    lr = self.learning_rate
    if lr is not None:
      if self.schedule == "fixed":
        ok, where = 0.0 < lr <= 1.0, "(0, 1]"
      else:
        lo, hi = ADAPTIVE_LR_BOUNDS
        ok, where = lo <= lr <= hi, f"[{lo:g}, {hi:g}] under the adaptive schedule"
      if not ok:
        raise FastStairInputError(f"--ppo.learning-rate must be in {where}, got {lr}")
    floor = self.learning_rate_min
    if floor is not None:
      lo, hi = ADAPTIVE_LR_BOUNDS
      if self.schedule == "fixed":
        raise FastStairInputError(
          f"--ppo.learning-rate-min {floor} needs the adaptive schedule, got --ppo.schedule fixed"
        )
      if not lo <= floor <= hi:
        raise FastStairInputError(
          f"--ppo.learning-rate-min must be in [{lo:g}, {hi:g}], got {floor}"
        )
      if lr is not None and lr < floor:
        raise FastStairInputError(
          f"--ppo.learning-rate {lr} is below --ppo.learning-rate-min {floor}"
        )
    if self.desired_kl is not None and not 0 < self.desired_kl <= 1.0:
      raise FastStairInputError(f"--ppo.desired-kl must be in (0, 1], got {self.desired_kl}")
    if self.entropy_coef is not None and not 0.0 <= self.entropy_coef <= 1.0:  # NaN fails too
      raise FastStairInputError(f"--ppo.entropy-coef must be in [0, 1], got {self.entropy_coef}")

  def apply(
    self, cfg: RslRlOnPolicyRunnerCfg, num_envs: int | None = None
  ) -> RslRlOnPolicyRunnerCfg:
    """Set the given settings on `cfg` (in place; returns it). With `num_envs`, a mini-batch
    count above the resolved rollout's samples is refused."""
    self.check()
    if self.rollout_steps is not None:
      cfg.num_steps_per_env = self.rollout_steps
    alg = cfg.algorithm
    for name, value in (
      ("num_mini_batches", self.mini_batches),
      ("num_learning_epochs", self.epochs),
      ("learning_rate", self.learning_rate),
      ("desired_kl", self.desired_kl),
      ("schedule", self.schedule),
      ("learning_rate_min", self.learning_rate_min),
      ("entropy_coef", self.entropy_coef),
    ):
      if value is not None:
        setattr(alg, name, value)
    if self.symmetry is not None:
      alg.symmetry_cfg = {
        "data_augmentation_func": SYMMETRY_FUNC,
        "use_data_augmentation": self.symmetry == "augmentation",
        "use_mirror_loss": self.symmetry == "mirror-loss",
        "mirror_loss_coeff": 1.0,
      }
    if alg.schedule == "fixed":
      alg.desired_kl = None  # rsl_rl then skips the KL estimate it would only log
    if alg.learning_rate < alg.learning_rate_min and alg.schedule == "adaptive":
      floor = "" if self.learning_rate_min is not None else " (the recipe's floor)"
      raise FastStairInputError(
        f"--ppo.learning-rate-min {alg.learning_rate_min}{floor} is above this stage's starting "
        f"learning rate {alg.learning_rate}: give --ppo.learning-rate-min at or below it, or a "
        "higher --ppo.learning-rate"
      )
    samples = None if num_envs is None else num_envs * cfg.num_steps_per_env
    if samples is not None and alg.num_mini_batches > samples:
      raise FastStairInputError(
        f"--ppo.mini-batches {alg.num_mini_batches} is more than a rollout's {samples} samples "
        f"({num_envs} envs x {cfg.num_steps_per_env} steps)"
      )
    return cfg

  def summary(self) -> str:
    """The changed settings, ``name=value`` (``recipe`` when none is)."""
    changed = [
      f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
      for k, v in asdict(self).items()
      if v is not None
    ]
    return ", ".join(changed) or "recipe"

  def to_json(self) -> dict:
    return asdict(self)

  @classmethod
  def from_json(cls, data: object, path: str = "ppo") -> PpoSettings:
    f = Fields(data, path)
    f.only(asdict(cls()))

    def opt(key, read):
      return None if key not in f or f.raw(key) is None else read(key)

    settings = cls(
      rollout_steps=opt("rollout_steps", lambda k: f.integer(k, minimum=1)),
      mini_batches=opt("mini_batches", lambda k: f.integer(k, minimum=1)),
      epochs=opt("epochs", lambda k: f.integer(k, minimum=1)),
      learning_rate=opt("learning_rate", f.number),
      desired_kl=opt("desired_kl", f.number),
      schedule=opt("schedule", lambda k: f.choice(k, SCHEDULES)),
      learning_rate_min=opt("learning_rate_min", f.number),
      entropy_coef=opt("entropy_coef", f.number),
      symmetry=opt("symmetry", lambda k: f.choice(k, SYMMETRY_MODES)),
    )
    try:
      settings.check()
    except FastStairInputError as e:
      raise FieldError(f"{path}: {e}") from None
    return settings
