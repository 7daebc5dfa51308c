"""The sim-to-sim scenes as mjlab sub-terrains: the 15 cm flight and the 33-step tower.

`faststair sim2sim` runs the stair task itself on one of these instead of the curriculum grid
(`faststair.tasks.stairs_env_cfg.sim_to_sim_scene`): mjlab's terrain generator builds them as one
patch, centred on the world origin, so each layout's coordinates are world coordinates. Every
geom is in geom group 0 (the group the map scan sees) on mjlab's static ``terrain`` body and
named ``terrain_*``; the stairs are boxes (the tower's turned about z) and the tower's column a
cylinder, which `faststair.engines.mujoco_c.terrain_rays` casts onto exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from mjlab.terrains.terrain_generator import SubTerrainCfg, TerrainGeometry, TerrainOutput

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
  def start_pose(self) -> tuple[float, float, float]:
    """(x, y, yaw) of the robot's start: the world origin, facing the flight (+x)."""
    return 0.0, 0.0, 0.0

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


SCENE_PATCH = (40.0, 40.0)
"""Size of a scene's patch [m]: flat ground around the scene, far beyond where a run can reach
(the stairs15 profile covers at most 17.6 m from the start at 1.6 m/s)."""


class _Builder:
  """Adds the scene's geoms to mjlab's ``terrain`` body at world coordinates: the generator
  moves each patch's geoms by the patch corner, (-size / 2, -size / 2) for its one patch."""

  def __init__(self, spec: mujoco.MjSpec, size: tuple[float, float]):
    self.spec, self.body = spec, spec.body("terrain")
    self.offset = np.array([size[0] / 2, size[1] / 2, 0.0])
    self.geoms: list[TerrainGeometry] = []

  def add(self, name: str, kind: mujoco.mjtGeom, center, size, yaw: float = 0.0, **kw) -> None:
    geom = self.body.add_geom(
      name=name,
      type=kind,
      pos=(np.asarray(center, dtype=np.float64) + self.offset).tolist(),
      size=list(size),
      quat=quat_of_yaw(yaw).tolist(),
      group=TERRAIN_GROUP,
      **kw,
    )
    self.geoms.append(TerrainGeometry(geom=geom))

  def box(self, name: str, center, half, yaw: float = 0.0) -> None:
    self.add(name, mujoco.mjtGeom.mjGEOM_BOX, center, half, yaw, rgba=[0.7, 0.65, 0.55, 1])

  def floor(self, size: tuple[float, float]) -> None:
    """Flat ground over the patch (its top at z = 0), checkered so that a ``--video``'s camera,
    which follows the robot, shows it move; a sky and a sun. Textures and lights are
    render-only."""
    spec = self.spec
    spec.add_texture(
      name="scene_sky",
      type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
      builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
      rgb1=[0.55, 0.7, 0.85],
      rgb2=[0.1, 0.12, 0.15],
      width=64,
      height=384,
    )
    spec.add_texture(
      name="scene_floor",
      type=mujoco.mjtTexture.mjTEXTURE_2D,
      builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
      rgb1=[0.42, 0.46, 0.5],
      rgb2=[0.55, 0.6, 0.64],
      width=64,
      height=64,
    )
    material = spec.add_material(name="scene_floor", texrepeat=[1, 1], texuniform=True)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "scene_floor"
    # From above, behind (-x) and the left (+y) of a robot climbing along +x: treads bright,
    # risers half lit, the side facing the side-on camera (-y) dimmer, so the step profile
    # stands out. No shadows: they triple the time per frame on a software rasteriser.
    spec.worldbody.add_light(
      name="scene_sun",
      type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
      dir=[0.4, -0.3, -1.0],
      diffuse=[0.6, 0.6, 0.6],
      ambient=[0.15, 0.15, 0.15],
      castshadow=False,
    )
    self.add(
      "terrain_floor",
      mujoco.mjtGeom.mjGEOM_BOX,
      (0.0, 0.0, -0.05),
      (size[0] / 2, size[1] / 2, 0.05),
      material="scene_floor",
    )

  def output(self, start_xy: tuple[float, float]) -> TerrainOutput:
    """The patch's geoms, its spawn origin at the run's start (world x, y on the ground)."""
    return TerrainOutput(origin=np.array([*start_xy, 0.0]) + self.offset, geometries=self.geoms)


STAIRS15 = StairsLayout(rise=0.15, tread=0.30, steps=10, start_x=2.0, top_length=2.0)
"""The stairs15 scene: 10 steps of 15 cm x 30 cm from x = 2 m, a 2 m landing, the flight down."""


def add_stairs(
  spec: mujoco.MjSpec,
  size: tuple[float, float] = SCENE_PATCH,
  layout: StairsLayout = STAIRS15,
  *,
  width: float = 3.0,
) -> tuple[StairsLayout, TerrainOutput]:
  """A straight flight up along +x, a landing, and the same flight down (paper Fig. 8), `width`
  wide, on a patch of `size`; the robot starts at the world origin."""
  rise, tread, steps, start_x = layout.rise, layout.tread, layout.steps, layout.start_x
  top_length = layout.top_length
  b = _Builder(spec, size)
  b.floor(size)
  for n in range(steps):
    h = (n + 1) * rise
    up_x = start_x + (n + 0.5) * tread
    down_x = layout.end_x - (n + 0.5) * tread
    b.box(f"terrain_up_{n}", (up_x, 0.0, h / 2), (tread / 2, width / 2, h / 2))
    b.box(f"terrain_down_{n}", (down_x, 0.0, h / 2), (tread / 2, width / 2, h / 2))
  top_h = steps * rise
  b.box(
    "terrain_top",
    (layout.top_start + top_length / 2, 0.0, top_h / 2),
    (top_length / 2, width / 2, top_h / 2),
  )
  return layout, b.output(layout.start_pose[:2])


def tower_layout(
  *,
  rise: float = 0.17,
  steps: int = 33,
  inner_radius: float = 1.6,
  outer_radius: float = 3.2,
  tread: float = 0.32,
  run_up: float = 0.5,
  top_length: float = 1.6,
) -> TowerLayout:
  """The tower `add_tower` builds: each tread spans tread / R of angle on the walking radius
  R, the first riser `run_up` of arc from the start, a landing of `top_length` (whole treads)."""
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
  return layout


def add_tower(
  spec: mujoco.MjSpec,
  size: tuple[float, float] = SCENE_PATCH,
  layout: TowerLayout | None = None,
) -> tuple[TowerLayout, TerrainOutput]:
  """A spiral staircase around a central column (the paper's Canton Tower run: 33 steps of
  17 cm; `layout`, default `tower_layout()`), climbing counter-clockwise from a run-up on the
  ground, on a patch of `size` centred on the column; the robot starts at
  `TowerLayout.start_pose`.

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
  layout = layout or tower_layout()
  rise, steps = layout.rise, layout.steps
  inner_radius, outer_radius = layout.inner_radius, layout.outer_radius
  alpha = layout.step_angle
  landing = round(layout.top_angle / alpha)
  b = _Builder(spec, size)
  b.floor(size)
  x0, x1, y1 = inner_radius * math.cos(alpha), outer_radius, outer_radius * math.sin(alpha)
  half = ((x1 - x0) / 2, y1 / 2, rise / 2)

  def slab(name: str, a: float, top: float, sign: float = 1.0) -> None:
    """The box with its face on the radial line at angle a, covering the next alpha of angle
    (sign +1) or the previous alpha (sign -1)."""
    c_xy = rotate_xy(np.array([(x0 + x1) / 2, sign * y1 / 2]), a)
    b.box(name, (*c_xy.tolist(), top - rise / 2), half, yaw=a)

  for n in range(steps):
    slab(f"terrain_step_{n}", layout.riser_angle(n), (n + 1) * rise)
  # The landing: the last slab hangs back from the end angle, so the landing ends on a radial
  # line too (a forward slab would overhang it by up to outer sin alpha inside).
  for k in range(landing - 1):
    slab(f"terrain_top_{k}", layout.riser_angle(steps + k), layout.top_height)
  slab(f"terrain_top_{landing - 1}", layout.end_angle, layout.top_height, sign=-1.0)
  column_half = (steps + 3) * rise / 2
  b.add(
    "terrain_column",
    mujoco.mjtGeom.mjGEOM_CYLINDER,
    (0.0, 0.0, column_half),
    (inner_radius, column_half, 0),
    rgba=[0.6, 0.6, 0.6, 1],
  )
  return layout, b.output(layout.start_pose[:2])


SCENES = ("stairs15", "tower")
"""The sim-to-sim scenes, by name."""

_BUILDERS = {"stairs15": add_stairs, "tower": add_tower}


def scene_layout(scene: str) -> StairsLayout | TowerLayout:
  """The layout of the scene `scene` names (as `SceneTerrainCfg` builds it)."""
  if scene == "stairs15":
    return STAIRS15
  if scene == "tower":
    return tower_layout()
  raise ValueError(f"unknown scene {scene!r}; scenes: {', '.join(SCENES)}")


@dataclass(kw_only=True)
class SceneTerrainCfg(SubTerrainCfg):
  """One sim-to-sim scene as an mjlab sub-terrain: a generator's only patch, of `SCENE_PATCH`
  (difficulty and rng are unused: a scene is one fixed layout, `scene_layout`)."""

  scene: str
  """``stairs15`` or ``tower``."""
  size: tuple[float, float] = SCENE_PATCH

  def __post_init__(self) -> None:
    scene_layout(self.scene)  # an unknown name is refused here

  def function(
    self, difficulty: float, spec: mujoco.MjSpec, rng: np.random.Generator
  ) -> TerrainOutput:
    del difficulty, rng
    return _BUILDERS[self.scene](spec, self.size)[1]
