"""Sim-to-sim scenes as box geoms added to an MjSpec: the 15 cm flight and the 33-step tower.

Every terrain geom is in geom group 0 (the group the elevation-map rays see, as in mjlab) and
named ``terrain_*``. Each builder returns the scene's layout, for the run and its report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from faststair.utils.frames import quat_of_yaw, rotate_xy

TERRAIN_GROUP = 0


@dataclass(frozen=True)
class StairsLayout:
  rise: float
  tread: float
  steps: int
  start_x: float
  """x of the first riser of the ascent [m]."""
  top_length: float

  @property
  def top_start(self) -> float:
    return self.start_x + self.steps * self.tread

  @property
  def end_x(self) -> float:
    """x where the descent reaches the ground again."""
    return self.top_start + self.top_length + self.steps * self.tread

  def height_at(self, x: float) -> float:
    """Terrain height at world x on the flight's centre line: the lower of the ascent (a
    staircase up along +x from `start_x`) and the descent (one up along -x from `end_x`)."""
    from faststair.terrain.heightmaps import staircase_height  # torch: loaded on first use

    up = staircase_height(
      x, rise=self.rise, tread=self.tread, first_edge=self.start_x, steps=self.steps
    )
    down = staircase_height(
      -x, rise=self.rise, tread=self.tread, first_edge=-self.end_x, steps=self.steps
    )
    return float(min(up, down))


@dataclass(frozen=True)
class TowerLayout:
  """A one-turn-or-less spiral staircase climbing counter-clockwise (seen from above).

  Angles are about the column's axis (the world z axis) from the +x axis. The robot starts on
  the ground at angle 0 on the walking radius, facing along the circle; riser n (n = 0 ..
  steps - 1) lies on the radial line at ``start_angle + n * step_angle`` and step n's tread,
  ``(n + 1) * rise`` high, spans the sector up to the next riser; past the last riser a landing
  at the top height spans ``top_angle``.
  """

  rise: float
  steps: int
  inner_radius: float
  outer_radius: float
  step_angle: float
  """Angle each tread spans [rad]: tread / walking radius."""
  start_angle: float = 0.0
  """Angle of the first riser [rad]: the run-up from the start, run_up / walking radius."""
  top_angle: float = 0.0
  """Angle the top landing spans [rad]."""

  @property
  def walk_radius(self) -> float:
    return 0.5 * (self.inner_radius + self.outer_radius)

  @property
  def top_height(self) -> float:
    return self.steps * self.rise

  def riser_angle(self, n: int) -> float:
    """Angle of riser n [rad]; ``riser_angle(steps)`` is where the top landing begins."""
    return self.start_angle + n * self.step_angle

  @property
  def end_angle(self) -> float:
    """Angle where the top landing ends [rad] (< 2 pi: nothing is built over the start)."""
    return self.riser_angle(self.steps) + self.top_angle

  @property
  def start_pose(self) -> tuple[float, float, float]:
    """(x, y, yaw) of the robot's start: angle 0 on the walking radius, facing the tangent."""
    return self.walk_radius, 0.0, math.pi / 2

  def angle_of(self, x: float, y: float) -> float:
    """Angle of (x, y) in [0, 2 pi) [rad]."""
    return math.atan2(y, x) % (2 * math.pi)

  def height_at(self, x: float, y: float) -> float:
    """Terrain height at world (x, y) on the ring between the radii (0 off the staircase)."""
    if not self.inner_radius <= math.hypot(x, y) <= self.outer_radius:
      return 0.0
    a = self.angle_of(x, y)
    if a < self.start_angle or a > self.end_angle:
      return 0.0
    from faststair.terrain.heightmaps import staircase_height  # torch: loaded on first use

    # A staircase in the angle: step n spans [riser n, riser n + 1) at (n + 1) rise.
    return float(
      staircase_height(
        a, rise=self.rise, tread=self.step_angle, first_edge=self.start_angle, steps=self.steps
      )
    )


def _floor(spec: mujoco.MjSpec) -> None:
  """The ground plane, and what a ``--video`` needs to show the scene: a sky, a sun and a
  checkered floor (a uniform one would hide the robot's motion under a camera that follows
  it). Textures and lights are render-only: physics and ray casts are unchanged."""
  spec.add_texture(
    name="sky",
    type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
    builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
    rgb1=[0.55, 0.7, 0.85],
    rgb2=[0.1, 0.12, 0.15],
    width=64,
    height=384,
  )
  spec.add_texture(
    name="floor",
    type=mujoco.mjtTexture.mjTEXTURE_2D,
    builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
    rgb1=[0.42, 0.46, 0.5],
    rgb2=[0.55, 0.6, 0.64],
    width=64,
    height=64,
  )
  floor = spec.add_material(name="floor", texrepeat=[1, 1], texuniform=True)
  floor.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor"
  # From above, behind (-x) and the left (+y) of a robot climbing along +x: treads bright,
  # risers half lit, and the flight's side that faces the side-on camera (-y) lit only by the
  # dimmed headlight, so the step profile stands out. No shadows: they triple the time per
  # frame on a software rasteriser.
  spec.worldbody.add_light(
    name="sun",
    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
    dir=[0.4, -0.3, -1.0],
    diffuse=[0.6, 0.6, 0.6],
    ambient=[0.15, 0.15, 0.15],
    castshadow=False,
  )
  spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
  spec.visual.headlight.ambient = [0.1, 0.1, 0.1]
  spec.worldbody.add_geom(
    name="terrain_floor",
    type=mujoco.mjtGeom.mjGEOM_PLANE,
    size=[50, 50, 0.1],
    group=TERRAIN_GROUP,
    material="floor",
  )


def _box(spec: mujoco.MjSpec, name: str, center, half, yaw: float = 0.0) -> None:
  spec.worldbody.add_geom(
    name=name,
    type=mujoco.mjtGeom.mjGEOM_BOX,
    pos=list(center),
    size=list(half),
    quat=quat_of_yaw(yaw).tolist(),
    group=TERRAIN_GROUP,
    rgba=[0.7, 0.65, 0.55, 1],
  )


def add_stairs(
  spec: mujoco.MjSpec,
  *,
  rise: float = 0.15,
  tread: float = 0.30,
  steps: int = 10,
  start_x: float = 2.0,
  top_length: float = 2.0,
  width: float = 3.0,
) -> StairsLayout:
  """A straight flight up along +x, a landing, and the same flight down (paper Fig. 8)."""
  layout = StairsLayout(rise, tread, steps, start_x, top_length)
  _floor(spec)
  for n in range(steps):
    h = (n + 1) * rise
    up_x = start_x + (n + 0.5) * tread
    down_x = layout.end_x - (n + 0.5) * tread
    _box(spec, f"terrain_up_{n}", (up_x, 0.0, h / 2), (tread / 2, width / 2, h / 2))
    _box(spec, f"terrain_down_{n}", (down_x, 0.0, h / 2), (tread / 2, width / 2, h / 2))
  top_h = steps * rise
  _box(
    spec,
    "terrain_top",
    (layout.top_start + top_length / 2, 0.0, top_h / 2),
    (top_length / 2, width / 2, top_h / 2),
  )
  return layout


def add_tower(
  spec: mujoco.MjSpec,
  *,
  rise: float = 0.17,
  steps: int = 33,
  inner_radius: float = 1.6,
  outer_radius: float = 3.2,
  tread: float = 0.32,
  run_up: float = 0.5,
  top_length: float = 1.6,
) -> TowerLayout:
  """A spiral staircase around a central column (the paper's Canton Tower run: 33 steps of
  17 cm), climbing counter-clockwise from a run-up on the ground.

  Geometry: walking radius R = (inner + outer) / 2 = 2.4 m, each tread spans the angle
  alpha = tread / R (0.32 m on R), 33 steps turn 4.4 rad, so the spiral and its landing stay
  under one turn and nothing hangs over the start. At 1.6 m/s the circle asks a yaw rate of
  v / R = 0.67 rad/s, headroom under the trained +-1 rad/s for the follower's corrections
  (`faststair.sim2sim.runner.tower_command`). The first riser is `run_up` of arc ahead of the
  start, so the robot starts on the ground clear of the first step; past the last step a
  landing of `top_length` arc at the top height.

  Each step is a slab one rise thick (the underside of the spiral is open) whose back face lies
  on its riser's radial line: a box in the riser's frame (x radial, y along the climb) that
  covers the sector [riser n, riser n + 1] between the radii, x in [inner cos alpha, outer],
  y in [0, outer sin alpha]. What it covers beyond the next riser lies under step n + 1, so
  every tread is exactly its sector and every riser is radial. The landing's slabs are the
  same boxes at the top height, the last one laid back from the landing's end.
  """
  walk = 0.5 * (inner_radius + outer_radius)
  alpha = tread / walk
  landing = max(1, math.ceil(top_length / tread))
  layout = TowerLayout(
    rise,
    steps,
    inner_radius,
    outer_radius,
    step_angle=alpha,
    start_angle=run_up / walk,
    top_angle=landing * alpha,
  )
  if layout.end_angle >= 2 * math.pi:
    raise ValueError(
      f"the tower turns {layout.end_angle:.2f} rad >= 2 pi: widen the walking radius or use "
      "fewer steps (the layout assumes one turn at most)"
    )
  _floor(spec)
  x0, x1, y1 = inner_radius * math.cos(alpha), outer_radius, outer_radius * math.sin(alpha)
  half = ((x1 - x0) / 2, y1 / 2, rise / 2)

  def slab(name: str, a: float, top: float, sign: float = 1.0) -> None:
    """The box with its face on the radial line at angle a, covering the next alpha of angle
    (sign +1) or the previous alpha (sign -1)."""
    c_xy = rotate_xy(np.array([(x0 + x1) / 2, sign * y1 / 2]), a)
    _box(spec, name, (*c_xy.tolist(), top - rise / 2), half, yaw=a)

  for n in range(steps):
    slab(f"terrain_step_{n}", layout.riser_angle(n), (n + 1) * rise)
  # The landing: the last slab hangs back from the end angle, so the landing ends on a radial
  # line too (a forward slab would overhang it by up to outer sin alpha inside).
  for k in range(landing - 1):
    slab(f"terrain_top_{k}", layout.riser_angle(steps + k), layout.top_height)
  slab(f"terrain_top_{landing - 1}", layout.end_angle, layout.top_height, sign=-1.0)
  spec.worldbody.add_geom(
    name="terrain_column",
    type=mujoco.mjtGeom.mjGEOM_CYLINDER,
    size=[inner_radius, (steps + 3) * rise / 2, 0],
    pos=[0, 0, (steps + 3) * rise / 2],
    group=TERRAIN_GROUP,
    rgba=[0.6, 0.6, 0.6, 1],
  )
  return layout
