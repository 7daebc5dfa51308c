"""Sim-to-sim scenes as box geoms added to an MjSpec: the 15 cm flight and the 33-step tower.

Every terrain geom is in geom group 0 (the group the elevation-map rays see, as in mjlab) and
named ``terrain_*``. Each builder returns the scene's layout, for the run and its report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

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
    """Terrain height at world x on the flight's centre line."""
    up = min(max(math.floor((x - self.start_x) / self.tread) + 1, 0), self.steps)
    down = min(max(math.floor((self.end_x - x) / self.tread) + 1, 0), self.steps)
    return self.rise * min(up, down)


@dataclass(frozen=True)
class TowerLayout:
  rise: float
  steps: int
  inner_radius: float
  outer_radius: float
  step_angle: float
  """Angle each step turns [rad]."""
  start_angle: float = 0.0

  @property
  def walk_radius(self) -> float:
    return 0.5 * (self.inner_radius + self.outer_radius)

  @property
  def top_height(self) -> float:
    return self.steps * self.rise


def _floor(spec: mujoco.MjSpec) -> None:
  spec.worldbody.add_geom(
    name="terrain_floor",
    type=mujoco.mjtGeom.mjGEOM_PLANE,
    size=[50, 50, 0.1],
    group=TERRAIN_GROUP,
    rgba=[0.5, 0.55, 0.6, 1],
  )


def _box(spec: mujoco.MjSpec, name: str, center, half, yaw: float = 0.0) -> None:
  quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
  spec.worldbody.add_geom(
    name=name,
    type=mujoco.mjtGeom.mjGEOM_BOX,
    pos=list(center),
    size=list(half),
    quat=quat,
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
  inner_radius: float = 0.8,
  outer_radius: float = 2.4,
  tread: float = 0.32,
) -> TowerLayout:
  """A spiral staircase around a central column: `steps` steps of `rise`, each a slab one rise
  thick turned by the angle that gives `tread` on the walking radius (the paper's Canton Tower
  run: 33 steps of 17 cm). Slabs, not solid blocks, so the flight one turn up leaves headroom.
  The robot starts at angle 0 on the ground before the first step."""
  walk = 0.5 * (inner_radius + outer_radius)
  layout = TowerLayout(rise, steps, inner_radius, outer_radius, step_angle=tread / walk)
  _floor(spec)
  radial = outer_radius - inner_radius
  for n in range(steps):
    angle = layout.start_angle + (n + 1) * layout.step_angle
    # Tangential width covers the arc at the outer radius, so neighbours overlap inside.
    half_t = 0.5 * layout.step_angle * outer_radius * 1.05
    c = (walk * math.cos(angle), walk * math.sin(angle), (n + 0.5) * rise)
    _box(spec, f"terrain_step_{n}", c, (radial / 2, half_t, rise / 2), yaw=angle)
  spec.worldbody.add_geom(
    name="terrain_column",
    type=mujoco.mjtGeom.mjGEOM_CYLINDER,
    size=[inner_radius, (steps + 3) * rise / 2, 0],
    pos=[0, 0, (steps + 3) * rise / 2],
    group=TERRAIN_GROUP,
    rgba=[0.6, 0.6, 0.6, 1],
  )
  return layout
