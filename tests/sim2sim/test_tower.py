"""The tower scene: the robot starts clear of the first step, the treads are the layout's
sectors, and the circle follower's yaw-rate command stays inside the trained band with room."""

import math

import mujoco
import numpy as np
import pytest

from faststair.robots import robot_spec
from faststair.sim2sim.raycast import MujocoMapScan, scene_model
from faststair.sim2sim.runner import Sim2Sim, tower_command
from faststair.tasks.stages import ANG_VEL_Z
from faststair.terrain.scenes import scene_layout

TOP_SPEED = 1.6
"""The run's default peak speed (`Sim2SimArgs.max_speed`), the paper's 1.65 m/s rounded."""
YAW_RATE_LIMIT = 0.8
"""The most |w_z| the tower may ask [rad/s]: 0.2 rad/s inside the trained band."""


def _stair_geoms(model: mujoco.MjModel) -> set[int]:
  names = ("terrain_step_", "terrain_top_")
  return {i for i in range(model.ngeom) if model.geom(i).name.startswith(names)}


def test_tower_starts_clear_of_its_first_step(zero_policy):
  _, policy = zero_policy
  sim = Sim2Sim(policy, "tower")
  sim.close()
  m, d = sim.model, sim.data  # env 0 after the task's reset, forwarded
  stairs = _stair_geoms(m)
  robot = [
    i
    for i in range(m.ngeom)
    if m.body(m.geom_bodyid[i]).name.startswith("robot/")
    and (m.geom_contype[i] or m.geom_conaffinity[i])
  ]
  assert robot and len(stairs) > 33
  # t = 0: no contact between a robot geom and a step ...
  pairs = [(c.geom1, c.geom2) for c in d.contact[: d.ncon]]
  assert not [p for p in pairs if (p[0] in stairs) != (p[1] in stairs)]
  # ... and not merely touching: every colliding robot geom is clear of every step by > 5 cm.
  gap = min(mujoco.mj_geomDistance(m, d, g, s, 1.0, None) for g in robot for s in stairs)
  assert gap > 0.05
  # The soles stand on the run-up's ground, on the walking radius.
  for site in sim.robot.foot_sites:
    x, y, z = d.site(f"robot/{site}").xpos
    assert sim.layout.height_at(x, y) == 0.0
    assert abs(z) < 0.01
  x, y, _ = d.qpos[0:3]
  assert math.hypot(x, y) == pytest.approx(sim.layout.walk_radius)


def test_tower_treads_are_the_layouts_sectors():
  """The map scan's rays anywhere on the ring see the layout's height: radial risers, one rise
  each, treads covering the whole width, the landing at the top, the ground before the first
  riser."""
  model, layout = scene_model(robot_spec("g1"), "tower")
  scan = MujocoMapScan(model, robot_spec("g1").planner)
  assert layout.end_angle < 2 * math.pi  # one turn at most: nothing over the start
  rng = np.random.default_rng(0)
  risers = np.array([layout.riser_angle(n) for n in range(layout.steps)] + [layout.end_angle])
  r = rng.uniform(layout.inner_radius + 0.02, layout.outer_radius - 0.02, 4000)
  a = rng.uniform(0.0, 2 * math.pi, 4000)
  # Skip rays within 1 cm of a riser's plane (both heights are right there).
  keep = np.min(np.abs(risers[None] - a[:, None]), axis=1) * r >= 0.01
  r, a = r[keep], a[keep]
  top = layout.top_height + 1.0
  pnt = np.stack([r * np.cos(a), r * np.sin(a), np.full_like(r, top)], -1)
  import torch

  h = top - scan.caster.cast_down(torch.from_numpy(pnt), 10.0)[0].numpy()
  expected = [layout.height_at(x, y) for x, y, _ in pnt]
  np.testing.assert_allclose(h, expected, atol=4e-6)  # float32 casts, as MuJoCo Warp's
  # The ground and every step's height were hit.
  assert set(np.round(h / layout.rise).astype(int)) == set(range(layout.steps + 1))


def _at(layout, r: float, angle: float, z: float = 0.8) -> np.ndarray:
  """A base position at radius `r` and `angle` about the column."""
  return np.array([r * math.cos(angle), r * math.sin(angle), z])


def test_tower_command_has_yaw_rate_headroom():
  layout = scene_layout("tower")
  R = layout.walk_radius
  assert YAW_RATE_LIMIT < ANG_VEL_Z[1]
  # The circle's own yaw rate at the top speed leaves room under the limit for corrections.
  assert TOP_SPEED / R <= YAW_RATE_LIMIT - 0.1
  # On the circle, facing its tangent: the feed-forward alone, uncapped.
  for a in np.linspace(0.0, layout.end_angle, 7):
    v, _, wz = tower_command(layout, _at(layout, R, a), a + math.pi / 2, TOP_SPEED)
    assert v == TOP_SPEED and wz == pytest.approx(TOP_SPEED / R)
  # Outside the circle it turns in harder, inside it turns less (radius correction).
  out = tower_command(layout, _at(layout, R + 0.05, 1.0), 1.0 + math.pi / 2, TOP_SPEED)[2]
  inside = tower_command(layout, _at(layout, R - 0.05, 1.0), 1.0 + math.pi / 2, TOP_SPEED)[2]
  assert inside < TOP_SPEED / R < out
  # Anywhere on the ring, any heading, up to and past the top speed: |w_z| <= 0.8 rad/s, and
  # the speed is capped so that the feed-forward v / R stays under the limit.
  for speed in (0.5, TOP_SPEED, 2.5):
    for r in np.linspace(layout.inner_radius, layout.outer_radius, 9):
      for a in np.linspace(0.0, 2 * math.pi, 13):
        for yaw in np.linspace(-math.pi, math.pi, 17):
          v, vy, wz = tower_command(layout, _at(layout, r, a), yaw, speed)
          assert abs(wz) <= YAW_RATE_LIMIT and vy == 0.0
          assert v <= speed and v / R < YAW_RATE_LIMIT
  # Up on the landing the follower stops the robot.
  landing = 0.5 * (layout.riser_angle(layout.steps) + layout.end_angle)
  z = layout.top_height + 0.7
  assert tower_command(layout, _at(layout, R, landing, z), landing + math.pi / 2, TOP_SPEED)[0] == 0
