"""The tower scene: the robot starts clear of the first step, the treads are the layout's
sectors, and the circle follower's yaw-rate command stays inside the trained band with room."""

import math
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from faststair.sim2sim.runner import Sim2Sim, tower_command
from faststair.sim2sim.scenes import add_tower
from faststair.tasks.stages import ANG_VEL_Z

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
  m, d = sim.model, sim.data
  stairs = _stair_geoms(m)
  robot = [
    i
    for i in range(m.ngeom)
    if m.body(m.geom_bodyid[i]).name.startswith("robot/")
    and (m.geom_contype[i] or m.geom_conaffinity[i])
  ]
  assert robot and len(stairs) > 33
  # t = 0 (reset ran mj_forward): no contact between a robot geom and a step ...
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
  """Ray casts anywhere on the ring see the layout's height: radial risers, one rise each,
  treads covering the whole width, the landing at the top, the ground before the first riser."""
  spec = mujoco.MjSpec()
  layout = add_tower(spec)
  model = spec.compile()
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  assert layout.end_angle < 2 * math.pi  # one turn at most: nothing over the start
  rng = np.random.default_rng(0)
  group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
  geom = np.zeros(1, dtype=np.int32)
  top = layout.top_height + 1.0
  seen = set()
  for _ in range(2000):
    r = rng.uniform(layout.inner_radius + 0.02, layout.outer_radius - 0.02)
    a = rng.uniform(0.0, 2 * math.pi)
    # Skip rays within 1 cm of a riser's plane (both heights are right there).
    risers = np.array([layout.riser_angle(n) for n in range(layout.steps)] + [layout.end_angle])
    if np.min(np.abs(risers - a)) * r < 0.01:
      continue
    p = np.array([r * math.cos(a), r * math.sin(a), top])
    h = top - mujoco.mj_ray(model, data, p, np.array([0, 0, -1.0]), group, 1, -1, geom)
    assert h == pytest.approx(layout.height_at(p[0], p[1]), abs=1e-6), (r, a)
    seen.add(round(h / layout.rise))
  assert seen == set(range(layout.steps + 1))  # the ground and every step's height were hit


def _sim_at(layout, r: float, angle: float, yaw: float, z: float = 0.8):
  """What `tower_command` reads of a `Sim2Sim`: the layout, the base position and its yaw."""
  qpos = np.array([r * math.cos(angle), r * math.sin(angle), z])
  return SimpleNamespace(layout=layout, data=SimpleNamespace(qpos=qpos), base_yaw=lambda: yaw)


def test_tower_command_has_yaw_rate_headroom():
  layout = add_tower(mujoco.MjSpec())
  R = layout.walk_radius
  assert YAW_RATE_LIMIT < ANG_VEL_Z[1]
  # The circle's own yaw rate at the top speed leaves room under the limit for corrections.
  assert TOP_SPEED / R <= YAW_RATE_LIMIT - 0.1
  # On the circle, facing its tangent: the feed-forward alone, uncapped.
  for a in np.linspace(0.0, layout.end_angle, 7):
    v, _, wz = tower_command(_sim_at(layout, R, a, a + math.pi / 2), TOP_SPEED)
    assert v == TOP_SPEED and wz == pytest.approx(TOP_SPEED / R)
  # Outside the circle it turns in harder, inside it turns less (radius correction).
  out = tower_command(_sim_at(layout, R + 0.05, 1.0, 1.0 + math.pi / 2), TOP_SPEED)[2]
  inside = tower_command(_sim_at(layout, R - 0.05, 1.0, 1.0 + math.pi / 2), TOP_SPEED)[2]
  assert inside < TOP_SPEED / R < out
  # Anywhere on the ring, any heading, up to and past the top speed: |w_z| <= 0.8 rad/s, and
  # the speed is capped so that the feed-forward v / R stays under the limit.
  for speed in (0.5, TOP_SPEED, 2.5):
    for r in np.linspace(layout.inner_radius, layout.outer_radius, 9):
      for a in np.linspace(0.0, 2 * math.pi, 13):
        for yaw in np.linspace(-math.pi, math.pi, 17):
          v, vy, wz = tower_command(_sim_at(layout, r, a, yaw), speed)
          assert abs(wz) <= YAW_RATE_LIMIT and vy == 0.0
          assert v <= speed and v / R < YAW_RATE_LIMIT
  # Up on the landing the follower stops the robot.
  landing = 0.5 * (layout.riser_angle(layout.steps) + layout.end_angle)
  z = layout.top_height + 0.7
  assert tower_command(_sim_at(layout, R, landing, landing + math.pi / 2, z), TOP_SPEED)[0] == 0
