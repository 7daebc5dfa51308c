"""The results of one `faststair eval` run (``OUT/results.json``), as one type.

`faststair eval success|velocity|foothold` (`faststair.eval.mjlab_eval.run_eval`) writes it;
the figures (`faststair.eval.figures`) and `faststair report` (`faststair.eval.report`) read
it. The file::

  {"eval": "success" | "velocity" | "foothold",
   "command": the command line ("" when not run from the CLI),
   "args": every option of the run, by field name,
   "policies": {name: {"checkpoint": ..., "perception": ..., <the kind's numbers>}}}

per policy, the kind's numbers are: success, ``{"<v>": {"success_ratio", "fall_ratio",
"median_reach_m"}}`` per commanded speed v (``f"{v:g}"``); velocity, ``"mae"`` (per robot) and
``"median_mae"``; foothold, ``{"<v>": {"mean_m", "touchdowns", "late_touchdowns"}}``. Each
policy also names the ``"engine"`` that stepped it. A condition recorded with ``--video-dir``
also has ``"video"`` (its clip's path), beside its numbers. Files written before the engine and
the reach were recorded read without them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

from faststair.engines import ENGINE_NAMES, EngineName
from faststair.utils.fields import FieldError, Fields, read_json, reading
from faststair.utils.io import write_json_atomic

RESULTS_FILE = "results.json"
EvalKind = Literal["success", "velocity", "foothold"]
PERCEPTIONS = ("ground-truth", "camera")
_POLICY_KEYS = ("checkpoint", "perception", "engine")
"""A success or foothold policy's entries besides its speeds."""


def speed_key(v: float) -> str:
  """A commanded speed as results.json names it (``0.5``, ``2``)."""
  return f"{v:g}"


@dataclass(kw_only=True, frozen=True)
class EvalSetup:
  """The conditions every kind ran under (from ``args``)."""

  num_robots: int
  duration: float
  """Episode length [s]."""
  step_height: float
  """Stair rise [m]."""
  tread: float
  """Stair tread [m]."""

  KEYS: ClassVar[tuple[str, ...]] = ("num_robots", "duration", "step_height", "tread")

  @classmethod
  def from_args(cls, a: Fields) -> EvalSetup:
    return cls(
      num_robots=a.integer("num_robots", minimum=1),
      duration=a.number("duration"),
      step_height=a.number("step_height"),
      tread=a.number("tread"),
    )


# --- per policy --------------------------------------------------------------------------------
@dataclass(kw_only=True, frozen=True)
class SuccessPoint:
  """One commanded speed of a success eval."""

  success_ratio: float
  """Robots that reached the far edge without falling, over all."""
  fall_ratio: float
  median_reach_m: float | None = None
  """Median over the robots of the farthest their base got from the staircase's centre in the
  first episode, max(|x|, |y|) [m] (the far edge: success); None in a file that predates it.
  Where a policy that does not cross stops: at the pit, on the flight, or near the top."""
  video: str | None = None
  """The condition's clip (``--video-dir``), else None."""

  def to_json(self) -> dict:
    out: dict[str, Any] = {"success_ratio": self.success_ratio, "fall_ratio": self.fall_ratio}
    if self.median_reach_m is not None:
      out["median_reach_m"] = self.median_reach_m
    return out | ({"video": self.video} if self.video is not None else {})

  @classmethod
  def from_json(cls, f: Fields) -> SuccessPoint:
    return cls(
      success_ratio=f.number("success_ratio"),
      fall_ratio=f.number("fall_ratio"),
      median_reach_m=f.number("median_reach_m") if "median_reach_m" in f else None,
      video=f.text("video") if "video" in f else None,
    )


@dataclass(kw_only=True, frozen=True)
class FootholdPoint:
  """One commanded speed of a foothold eval."""

  mean_m: float
  """Mean planar distance between a swing's target and its touchdown [m]; NaN without one."""
  touchdowns: int
  late_touchdowns: int
  """Of the touchdowns, those after the gait clock had switched feet."""
  video: str | None = None
  """The condition's clip (``--video-dir``), else None."""

  def to_json(self) -> dict:
    out = {
      "mean_m": self.mean_m,
      "touchdowns": self.touchdowns,
      "late_touchdowns": self.late_touchdowns,
    }
    return out | ({"video": self.video} if self.video is not None else {})

  @classmethod
  def from_json(cls, f: Fields) -> FootholdPoint:
    return cls(
      mean_m=f.number("mean_m"),
      touchdowns=f.integer("touchdowns", minimum=0),
      late_touchdowns=f.integer("late_touchdowns", minimum=0),
      video=f.text("video") if "video" in f else None,
    )


@dataclass(kw_only=True, frozen=True)
class SpeedsRun:
  """One policy's numbers per commanded speed (success and foothold evals)."""

  checkpoint: str
  perception: Literal["ground-truth", "camera"]
  by_speed: Mapping[float, SuccessPoint | FootholdPoint]
  """Commanded forward speed [m/s] -> its numbers, in the order run."""
  engine: EngineName | None = None
  """The engine that stepped it; None in a file that predates the record."""

  def to_json(self) -> dict:
    out: dict[str, Any] = {"checkpoint": self.checkpoint, "perception": self.perception}
    out |= _engine_json(self.engine)
    return out | {speed_key(v): p.to_json() for v, p in self.by_speed.items()}

  @classmethod
  def from_json(cls, f: Fields, point: type[SuccessPoint] | type[FootholdPoint]) -> SpeedsRun:
    by_speed = {}
    for key in f.keys():
      if key in _POLICY_KEYS:
        continue
      try:
        v = float(key)
      except ValueError:
        raise FieldError(f"{f.name(key)}: not a commanded speed (a number)") from None
      if not math.isfinite(v):
        raise FieldError(f"{f.name(key)}: not a commanded speed (a number)")
      by_speed[v] = point.from_json(f.obj(key))
    if not by_speed:
      raise FieldError(f"{f.path} holds no commanded speed")
    return cls(
      checkpoint=f.text("checkpoint"),
      perception=f.choice("perception", PERCEPTIONS),
      by_speed=by_speed,
      engine=_engine_of(f),
    )


@dataclass(kw_only=True, frozen=True)
class VelocityRun:
  """One policy's velocity-tracking errors."""

  checkpoint: str
  perception: Literal["ground-truth", "camera"]
  mae: tuple[float, ...]
  """Per robot, the mean absolute forward-velocity error [m/s]."""
  median_mae: float
  mean_mae: float
  """Mean over robots of `mae` [m/s]."""
  fall_ratio: float
  """Fraction of the robots that fell (a termination other than the time-out) [0, 1]."""
  engine: EngineName | None = None
  """The engine that stepped it; None in a file that predates the record."""
  video: str | None = None
  """The condition's clip (``--video-dir``), else None."""

  def to_json(self) -> dict:
    out = {
      "checkpoint": self.checkpoint,
      "perception": self.perception,
      **_engine_json(self.engine),
      "mae": list(self.mae),
      "median_mae": self.median_mae,
      "mean_mae": self.mean_mae,
      "fall_ratio": self.fall_ratio,
    }
    return out | ({"video": self.video} if self.video is not None else {})

  @classmethod
  def from_json(cls, f: Fields) -> VelocityRun:
    return cls(
      checkpoint=f.text("checkpoint"),
      perception=f.choice("perception", PERCEPTIONS),
      mae=f.numbers("mae"),
      median_mae=f.number("median_mae"),
      mean_mae=f.number("mean_mae"),
      fall_ratio=f.number("fall_ratio"),
      engine=_engine_of(f),
      video=f.text("video") if "video" in f else None,
    )


def _engine_json(engine: EngineName | None) -> dict:
  return {"engine": engine} if engine is not None else {}


def _engine_of(f: Fields) -> EngineName | None:
  return f.choice("engine", ENGINE_NAMES) if "engine" in f else None


# --- per kind ----------------------------------------------------------------------------------
@dataclass(kw_only=True, frozen=True)
class SuccessEval:
  """Traversal success per commanded speed (paper Fig. 9)."""

  KIND: ClassVar[EvalKind] = "success"
  KEYS: ClassVar[tuple[str, ...]] = ("direction",)
  direction: Literal["up", "down"]
  policies: Mapping[str, SpeedsRun]

  def __post_init__(self) -> None:
    _check_points(self.policies, SuccessPoint)

  def conditions(self) -> dict:
    return {"direction": self.direction}

  @classmethod
  def from_json(cls, a: Fields, policies: Fields) -> SuccessEval:
    return cls(
      direction=a.choice("direction", ("up", "down")),
      policies={n: SpeedsRun.from_json(policies.obj(n), SuccessPoint) for n in policies.keys()},
    )


@dataclass(kw_only=True, frozen=True)
class VelocityEval:
  """Velocity-tracking MAE under a resampled forward command (paper Fig. 10)."""

  KIND: ClassVar[EvalKind] = "velocity"
  KEYS: ClassVar[tuple[str, ...]] = ("vx_range", "resample_s", "terrain")
  vx_range: tuple[float, float]
  """The forward command's range [m/s]."""
  resample_s: float
  """Seconds between resamplings."""
  terrain: Literal["stairs", "flat"]
  """The staircase of the settings' step height and tread, or flat ground."""
  policies: Mapping[str, VelocityRun]

  def ground(self, setup: EvalSetup) -> str:
    """Where it ran, in words: ``flat ground`` or ``25 cm stairs``."""
    return "flat ground" if self.terrain == "flat" else f"{100 * setup.step_height:.0f} cm stairs"

  def conditions(self) -> dict:
    return {
      "vx_range": list(self.vx_range),
      "resample_s": self.resample_s,
      "terrain": self.terrain,
    }

  @classmethod
  def from_json(cls, a: Fields, policies: Fields) -> VelocityEval:
    lo, hi = a.numbers("vx_range", length=2)
    return cls(
      vx_range=(lo, hi),
      resample_s=a.number("resample_s"),
      terrain=a.choice("terrain", ("stairs", "flat")),
      policies={n: VelocityRun.from_json(policies.obj(n)) for n in policies.keys()},
    )


@dataclass(kw_only=True, frozen=True)
class FootholdEval:
  """Planned vs executed foothold distance per commanded speed (paper Fig. 7)."""

  KIND: ClassVar[EvalKind] = "foothold"
  KEYS: ClassVar[tuple[str, ...]] = ()
  policies: Mapping[str, SpeedsRun]

  def __post_init__(self) -> None:
    _check_points(self.policies, FootholdPoint)

  def conditions(self) -> dict:
    return {}

  @classmethod
  def from_json(cls, a: Fields, policies: Fields) -> FootholdEval:
    return cls(
      policies={n: SpeedsRun.from_json(policies.obj(n), FootholdPoint) for n in policies.keys()}
    )


def _check_points(policies: Mapping[str, SpeedsRun], point: type) -> None:
  """Every policy ran the same speeds (the tables and figures have one column per speed), and
  each speed has the kind's numbers."""
  speeds = None
  for name, run in policies.items():
    if speeds is not None and list(run.by_speed) != speeds:
      raise FieldError(f"policies.{name} ran the speeds {list(run.by_speed)}, not {speeds}")
    speeds = list(run.by_speed)
    for v, p in run.by_speed.items():
      if not isinstance(p, point):
        raise FieldError(f"{name} at {v:g} m/s has a {type(p).__name__}, not a {point.__name__}")


Experiment = SuccessEval | VelocityEval | FootholdEval
_KINDS: dict[str, type[SuccessEval] | type[VelocityEval] | type[FootholdEval]] = {
  cls.KIND: cls for cls in (SuccessEval, VelocityEval, FootholdEval)
}


# --- the file ----------------------------------------------------------------------------------
@dataclass(kw_only=True, frozen=True)
class EvalResults:
  """One evaluation's ``results.json``."""

  command: str
  """The command line that made it ("" when not run from the CLI)."""
  setup: EvalSetup
  experiment: Experiment
  """The kind's conditions and, per policy (in the order run), its numbers."""
  options: Mapping[str, Any]
  """The run's other options (``args`` less `setup`'s and the kind's conditions), as given:
  the record of how it ran, read by FastStair only where a file predates a typed field
  (`engine_of`)."""

  def __post_init__(self) -> None:
    typed = set(EvalSetup.KEYS) | set(self.experiment.KEYS)
    if clash := sorted(typed & set(self.options)):
      raise FieldError(f"options {clash} are typed fields, not options")
    if not self.experiment.policies:
      raise FieldError("no policy was evaluated")

  @classmethod
  def of_run(cls, command: str, args: Mapping[str, Any], experiment: Experiment) -> EvalResults:
    """The results of a run given `args` (its options by field name, as JSON values):
    `setup` is read from them and the rest kept as `options`, less the kind's conditions
    (`experiment`'s own)."""
    typed = set(EvalSetup.KEYS) | set(experiment.KEYS)
    options = {k: v for k, v in args.items() if k not in typed}
    return cls(
      command=command,
      setup=EvalSetup.from_args(Fields(dict(args), "args")),
      experiment=experiment,
      # As the file holds them (lists, not tuples): what is written reads back equal.
      options=json.loads(json.dumps(options)),
    )

  @property
  def kind(self) -> EvalKind:
    return self.experiment.KIND

  @property
  def policies(self) -> Mapping[str, SpeedsRun | VelocityRun]:
    return self.experiment.policies

  def engine_of(self, run: SpeedsRun | VelocityRun) -> EngineName | None:
    """The engine that stepped `run` (one of this file's policies): as recorded, or in a file
    written before the record, as its ``--engine`` and ``--device`` options resolve (auto: the
    camera variant and a CUDA device on mjlab, a CPU device on mujoco); None where they do
    not say (``--device auto``, or no such options)."""
    if run.engine is not None:
      return run.engine
    engine, device = self.options.get("engine"), self.options.get("device")
    if engine in ENGINE_NAMES:
      return engine
    if engine != "auto" or not isinstance(device, str) or device == "auto":
      return None
    return "mjlab" if run.perception == "camera" or device.startswith("cuda") else "mujoco"

  def speeds(self) -> list[float]:
    """The commanded speeds of a success or foothold eval (its first policy's), in order."""
    first = next(iter(self.experiment.policies.values()))
    if not isinstance(first, SpeedsRun):
      raise TypeError(f"a {self.kind} eval has no speeds")
    return list(first.by_speed)

  def to_json(self) -> dict:
    args = {**self.options, **{k: getattr(self.setup, k) for k in EvalSetup.KEYS}}
    return {
      "eval": self.kind,
      "command": self.command,
      "args": args | self.experiment.conditions(),
      "policies": {n: r.to_json() for n, r in self.experiment.policies.items()},
    }

  @classmethod
  def from_json(cls, d: Any, source: Path | str = RESULTS_FILE) -> EvalResults:
    """The results in `d` (a parsed results.json); a missing or malformed field is an error
    naming `source` and the field."""
    with reading(source):
      f = Fields(d)
      kind = _KINDS[f.choice("eval", tuple(_KINDS))]
      a = f.obj("args")
      typed = set(EvalSetup.KEYS) | set(kind.KEYS)
      return cls(
        command=f.text("command", empty=True),
        setup=EvalSetup.from_args(a),
        experiment=kind.from_json(a, f.obj("policies")),
        options={k: v for k, v in a.d.items() if k not in typed},
      )

  def write(self, out_dir: Path) -> Path:
    """Write ``out_dir/results.json`` atomically; returns its path."""
    path = Path(out_dir) / RESULTS_FILE
    write_json_atomic(path, self.to_json())
    return path

  @classmethod
  def read(cls, path: Path) -> EvalResults:
    """The results in a results.json file."""
    return cls.from_json(read_json(path, "eval results file"), path)
