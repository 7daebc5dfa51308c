"""The result of one `faststair sim2sim` run (``OUT/<scene>.json``), as one type.

`faststair sim2sim` (`faststair.sim2sim.command`) writes it; `faststair report`
(`faststair.eval.report`) reads it. It lives here, in the layer below both, because eval and
sim2sim are one layer and import nothing of each other (tests/test_layers.py): the exported
policy's own file format (`faststair.rl.export.PolicyMetadata`) sits in this package too.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from faststair.engines import ENGINE_NAMES
from faststair.utils.fields import FieldError, Fields, read_json, reading
from faststair.utils.io import write_json_atomic

Scene = Literal["stairs15", "tower"]
SCENES: tuple[Scene, ...] = ("stairs15", "tower")
PERCEPTIONS = ("ground-truth", "camera")


@dataclass(kw_only=True, frozen=True)
class StairsOutcome:
  """The 15 cm flight up, the landing and the flight down (scene ``stairs15``)."""

  rise_m: float
  final_x_m: float
  """The base's forward position at the end [m]."""
  passed_descent: bool
  """The base ended beyond the foot of the flight down."""


@dataclass(kw_only=True, frozen=True)
class TowerOutcome:
  """The spiral staircase (scene ``tower``)."""

  steps: int
  rise_m: float
  reached_top: bool
  time_to_top_s: float | None
  """When both soles were on the top landing [s]; None if they never were."""
  paper_time_to_top_s: float
  """The paper's Canton Tower time, for comparison [s]."""

  def __post_init__(self) -> None:
    if self.reached_top != (self.time_to_top_s is not None):
      raise FieldError(
        f"reached_top is {self.reached_top}, but time_to_top_s is {self.time_to_top_s}"
      )


@dataclass(kw_only=True, frozen=True)
class Sim2SimVideo:
  """The clip of the run (``--video``)."""

  path: str
  fps: float
  frames: int
  render_ms_mean: float
  """Offscreen rendering per frame [ms] (not part of the real-time factor)."""


@dataclass(kw_only=True, frozen=True)
class MapQuality:
  """The camera's fused map against the ray-cast truth (``--perception camera``)."""

  rmse_m: float
  """Over the cells both know, averaged over the control steps [m]."""
  coverage: float
  """Share of the map's cells the camera knows, averaged over the control steps."""
  perception_ms_mean: float
  """The camera map's fusion per control step [ms] (corruption, back-projection, fusion; its
  depth rays are cast with the env's other ray sensors)."""


@dataclass(kw_only=True, frozen=True)
class Sim2SimResult:
  """What one run measured (``<scene>.json``)."""

  scene: Scene
  command: str
  """The command line that made it ("" when not run from the CLI)."""
  policy: str
  """The ONNX policy's path."""
  perception: Literal["ground-truth", "camera"]
  simulated_s: float
  fell_at_s: float | None
  """When the robot fell [s]; None if it did not."""
  control_rate_hz: float
  real_time_factor: float
  """Simulated over wall time, rendering excluded."""
  compute_ms_mean: float
  """The policy's inference per control step [ms] (the observation is the env's, computed in
  its step)."""
  compute_ms_max: float
  deadline_misses: int
  """Control steps whose compute took longer than the control period."""
  peak_speed_mps: float
  """Peak measured forward speed [m/s]."""
  outcome: StairsOutcome | TowerOutcome
  """The scene's own outcome (`StairsOutcome` for stairs15, `TowerOutcome` for the tower)."""
  video: Sim2SimVideo | None
  """None without ``--video``."""
  map_quality: MapQuality | None
  """The camera's map (with ``--perception camera``; None with the ray-cast truth)."""
  engine: Literal["mujoco", "mjlab"] | None = None
  """The engine the run's one-env task ran on (None in a result written before it was
  recorded)."""

  def __post_init__(self) -> None:
    want = StairsOutcome if self.scene == "stairs15" else TowerOutcome
    if not isinstance(self.outcome, want):
      raise FieldError(f"a {self.scene} result has a {type(self.outcome).__name__}")
    if (self.perception == "camera") != (self.map_quality is not None):
      raise FieldError(
        f"map_rmse_m, map_coverage and perception_ms_mean are written with the camera's "
        f"perception and only then; this run's is {self.perception}"
      )

  @property
  def fell(self) -> bool:
    return self.fell_at_s is not None

  # --- the file ----------------------------------------------------------------------------
  def to_json(self) -> dict[str, Any]:
    out: dict[str, Any] = {
      "scene": self.scene,
      "command": self.command,
      "policy": self.policy,
      "simulated_s": self.simulated_s,
      "fell_at_s": self.fell_at_s,
      "control_rate_hz": self.control_rate_hz,
      "real_time_factor": self.real_time_factor,
      "compute_ms_mean": self.compute_ms_mean,
      "compute_ms_max": self.compute_ms_max,
      "deadline_misses": self.deadline_misses,
      "peak_speed_mps": self.peak_speed_mps,
      "fell": self.fell,
      "perception": self.perception,
    }
    if self.engine is not None:
      out["engine"] = self.engine
    if self.video is not None:
      v = self.video
      out.update(
        video=v.path, video_fps=v.fps, video_frames=v.frames, render_ms_mean=v.render_ms_mean
      )
    o = self.outcome
    if isinstance(o, TowerOutcome):
      out.update(
        steps=o.steps,
        rise_m=o.rise_m,
        reached_top=o.reached_top,
        time_to_top_s=o.time_to_top_s,
        paper_time_to_top_s=o.paper_time_to_top_s,
      )
    else:
      out.update(rise_m=o.rise_m, final_x_m=o.final_x_m, passed_descent=o.passed_descent)
    if self.map_quality is not None:
      m = self.map_quality
      out.update(
        map_rmse_m=m.rmse_m, map_coverage=m.coverage, perception_ms_mean=m.perception_ms_mean
      )
    return out

  @classmethod
  def from_json(cls, d: Any, source: Path | str = "sim2sim.json") -> Sim2SimResult:
    """The result in `d` (a parsed ``<scene>.json``); a missing or malformed field is an error
    naming `source` and the field. The video's fields are there with ``--video`` (all or
    none), the map's with the camera's perception."""
    with reading(source):
      f = Fields(d)
      scene = f.choice("scene", SCENES)
      outcome: StairsOutcome | TowerOutcome
      if scene == "tower":
        outcome = TowerOutcome(
          steps=f.integer("steps", minimum=1),
          rise_m=f.number("rise_m"),
          reached_top=f.flag("reached_top"),
          time_to_top_s=f.number_or_none("time_to_top_s"),
          paper_time_to_top_s=f.number("paper_time_to_top_s"),
        )
      else:
        outcome = StairsOutcome(
          rise_m=f.number("rise_m"),
          final_x_m=f.number("final_x_m"),
          passed_descent=f.flag("passed_descent"),
        )
      video = None
      if "video" in f:
        video = Sim2SimVideo(
          path=f.text("video"),
          fps=f.number("video_fps"),
          frames=f.integer("video_frames", minimum=0),
          render_ms_mean=f.number("render_ms_mean"),
        )
      perception = f.choice("perception", PERCEPTIONS)
      quality = None
      if perception == "camera":
        quality = MapQuality(
          rmse_m=f.number("map_rmse_m"),
          coverage=f.number("map_coverage"),
          perception_ms_mean=f.number("perception_ms_mean"),
        )
      result = cls(
        scene=scene,
        command=f.text("command", empty=True),
        policy=f.text("policy"),
        perception=perception,
        simulated_s=f.number("simulated_s"),
        fell_at_s=f.number_or_none("fell_at_s"),
        control_rate_hz=f.number("control_rate_hz"),
        real_time_factor=f.number("real_time_factor"),
        compute_ms_mean=f.number("compute_ms_mean"),
        compute_ms_max=f.number("compute_ms_max"),
        deadline_misses=f.integer("deadline_misses", minimum=0),
        peak_speed_mps=f.number("peak_speed_mps"),
        outcome=outcome,
        video=video,
        map_quality=quality,
        engine=f.choice("engine", ENGINE_NAMES) if "engine" in f else None,
      )
      if f.flag("fell") != result.fell:
        raise FieldError(f"fell is {f.raw('fell')}, but fell_at_s is {result.fell_at_s}")
      return result

  def write(self, out_dir: Path) -> Path:
    """Write ``out_dir/<scene>.json`` atomically; returns its path."""
    path = Path(out_dir) / f"{self.scene}.json"
    write_json_atomic(path, self.to_json())
    return path

  @classmethod
  def read(cls, path: Path) -> Sim2SimResult:
    """The result in a ``<scene>.json`` file."""
    return cls.from_json(read_json(path, "sim2sim result"), path)
