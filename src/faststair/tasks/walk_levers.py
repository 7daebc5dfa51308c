"""The walking protocol's task levers (`WalkLevers`): light, so the CLI's help imports no mjlab.

Each lever is off by default, which is the recipe; `faststair bench walk` measures each against
its control at equal env steps before one is adopted (docs/learning.md). None is a Table I term:
Table I's weights stay the paper's, and these are the baseline's additions (the paper takes its
baseline reward from its group's gait-adaptive work, which drives the stepping phase).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

from faststair.utils.errors import FastStairInputError
from faststair.utils.fields import FieldError, Fields

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnvCfg

MAX_FEET_PHASE_WEIGHT = 10.0
"""Largest `--walk.feet-phase-weight` taken (UniLab's PPO preset: 1, holosoma's: 5)."""
FEET_PHASE_TERM = "feet_phase"
"""The reward term `--walk.feet-phase-weight` adds."""
PENALTY_CURRICULUM_TERM = "penalty_curriculum"
"""The curriculum term `--walk.penalty-curriculum` adds."""
ROUGH_TERRAIN = "rough"
"""The training grid's rough sub-terrain (`faststair.terrain.generators.SUB_TERRAINS`)."""


@dataclass(kw_only=True, frozen=True)
class WalkLevers:
  """Task levers of the walking protocol, each off (the recipe) unless set. Run options: a
  resume may change them, and the resolved env config records them."""

  feet_phase_weight: float = 0.0
  """Weight of the feet-phase reward (`feet_phase_height_exp`: the swing sole's height over the
  ground against a 9 cm bump of the task's gait clock, the stance sole at 0), in [0, 10]; 0
  leaves the term out."""
  penalty_curriculum: float | None = None
  """Start factor in (0, 1] of the penalty curriculum (`penalty_curriculum`: every negative
  reward weight scaled from it to 1x as the robots' episodes lengthen), e.g. 0.1; None: off."""
  rough_with_level: bool = False
  """The rough tiles' bumps grow with the curriculum level (mjlab's ``scale_with_difficulty``:
  flat at level 0, 1-6 cm at the top) instead of 1-6 cm at every level."""

  def check(self) -> None:
    """Raise `FastStairInputError` naming the first bad value (before any env is built)."""
    if not 0.0 <= self.feet_phase_weight <= MAX_FEET_PHASE_WEIGHT:
      raise FastStairInputError(
        f"--walk.feet-phase-weight must be in [0, {MAX_FEET_PHASE_WEIGHT:g}], "
        f"got {self.feet_phase_weight}"
      )
    start = self.penalty_curriculum
    if start is not None and not 0.0 < start <= 1.0:
      raise FastStairInputError(f"--walk.penalty-curriculum must be in (0, 1], got {start}")

  def apply(self, cfg: ManagerBasedRlEnvCfg) -> ManagerBasedRlEnvCfg:
    """Add the levers that are on to the task config `cfg` (in place; returns it)."""
    from mjlab.managers.curriculum_manager import CurriculumTermCfg
    from mjlab.managers.reward_manager import RewardTermCfg

    from faststair.tasks import mdp

    self.check()
    if self.feet_phase_weight > 0.0:
      cfg.rewards[FEET_PHASE_TERM] = RewardTermCfg(
        func=mdp.feet_phase_height_exp, weight=self.feet_phase_weight
      )
    if self.penalty_curriculum is not None:
      cfg.curriculum[PENALTY_CURRICULUM_TERM] = CurriculumTermCfg(
        func=mdp.penalty_curriculum, params={"start": self.penalty_curriculum}
      )
    if self.rough_with_level:
      rough = cfg.scene.terrain.terrain_generator.sub_terrains.get(ROUGH_TERRAIN)
      if rough is not None:
        rough.scale_with_difficulty = True
    return cfg

  def summary(self) -> str:
    """The levers that are on, ``name=value`` (``recipe`` when none is)."""
    on = [
      f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
      for k, v in asdict(self).items()
      if v not in (None, False, 0.0)
    ]
    return ", ".join(on) or "recipe"

  def to_json(self) -> dict:
    return asdict(self)

  @classmethod
  def from_json(cls, data: object, path: str = "walk") -> WalkLevers:
    f = Fields(data, path)
    unknown = set(f.keys()) - set(asdict(cls()))
    if unknown:
      raise FieldError(f"{path} has unknown fields {sorted(unknown)}")
    levers = cls(
      feet_phase_weight=f.number("feet_phase_weight") if "feet_phase_weight" in f else 0.0,
      penalty_curriculum=(
        f.number_or_none("penalty_curriculum") if "penalty_curriculum" in f else None
      ),
      rough_with_level=f.flag("rough_with_level") if "rough_with_level" in f else False,
    )
    try:
      levers.check()
    except FastStairInputError as e:
      raise FieldError(f"{path}: {e}") from None
    return levers
