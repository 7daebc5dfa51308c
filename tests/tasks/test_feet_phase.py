"""The swing-height reward `feet_phase_height_exp` (after UniLab's / holosoma's ``feet_phase``):
its kernels on hand-computed numbers, then the term on the real stair env (CPU, MuJoCo C)."""

from __future__ import annotations

import math

import pytest
import torch

from faststair.tasks.mdp.rewards import (
  feet_phase_exp,
  feet_phase_height_exp,
  feet_phase_target_height,
  feet_phase_travel_exp,
  ground_under_soles_w,
)
from faststair.utils.frames import world_to_yaw_xy, yaw_of_quat

APEX, SIGMA = 0.09, 0.008
FOOT = (0.20, 0.07)
TOUCH = 0.015
"""How far a standing sole's site may sit from its ground [m]: soft-contact penetration and the
sole collision model's offset from the site (a few mm), far below a 17 cm riser."""


def _bezier(t: float) -> float:
  """B(t) = t^3 + 3 t^2 (1 - t): the cubic Bezier of control points (0, 0, 1, 1)."""
  return t**3 + 3 * t**2 * (1 - t)


def test_the_bezier_bump_is_zero_at_the_ends_with_zero_slope():
  assert _bezier(0.0) == 0.0 and _bezier(1.0) == 1.0 and _bezier(0.5) == 0.5
  eps = 1e-6
  assert abs(_bezier(eps) - _bezier(0.0)) / eps < 1e-5
  assert abs(_bezier(1.0) - _bezier(1.0 - eps)) / eps < 1e-5


@pytest.mark.parametrize(
  ("progress", "swing"),
  [
    (0.0, 0.0),
    (0.125, APEX * 0.15625),  # B(1/4) = 1/64 + 9/64 = 10/64
    (0.25, 0.045),  # B(1/2) = 1/2
    (0.5, 0.09),
    (0.75, 0.045),
    (0.875, APEX * 0.15625),
  ],
)
def test_targets_by_hand(progress, swing):
  s = torch.full((2,), progress)
  swing_left = torch.tensor([True, False])
  got = feet_phase_target_height(s, swing_left, APEX)
  want = torch.tensor([[swing, 0.0], [0.0, swing]])  # (left, right); the stance foot at 0
  torch.testing.assert_close(got, want, atol=1e-7, rtol=0)


def test_targets_approach_zero_at_touch_down():
  got = feet_phase_target_height(torch.tensor([1.0 - 1e-4]), torch.tensor([True]), APEX)
  assert 0 < got[0, 0] < 2e-8 and got[0, 1] == 0


def test_reward_by_hand():
  height = torch.tensor([[0.01, 0.02], [0.09, 0.0], [0.0, 0.0]])
  target = torch.tensor([[0.0, 0.0], [0.09, 0.0], [0.09, 0.0]])
  got = feet_phase_exp(height, target, SIGMA)
  want = torch.tensor([math.exp(-0.0005 / 0.008), 1.0, math.exp(-0.0081 / 0.008)])
  torch.testing.assert_close(got, want, atol=1e-6, rtol=0)


def test_an_unseen_ground_is_no_error():
  height = torch.tensor([[math.nan, 0.02]])
  got = feet_phase_exp(height, torch.zeros(1, 2), SIGMA)
  torch.testing.assert_close(got, torch.tensor([math.exp(-0.0004 / 0.008)]))


def _step_edge_hits(edge_x: float = 0.0, rise: float = 0.17):
  """Ray hits on a 5 cm grid, z = 0 for x < edge_x and `rise` beyond: ``[1, N, 3]``."""
  x, y = torch.meshgrid(torch.arange(-10, 11) * 0.05, torch.arange(-6, 7) * 0.05, indexing="ij")
  z = torch.where(x < edge_x - 1e-9, 0.0, rise)
  return torch.stack((x, y, z), -1).reshape(1, -1, 3)


def test_the_ground_is_the_highest_point_under_the_sole():
  hits = _step_edge_hits()
  hit = torch.ones(hits.shape[:2], dtype=torch.bool)
  # Left: on the upper tread at x = 0.06, heel over the edge (sole spans x in [-0.04, 0.16]).
  # Right: on the lower tread at x = -0.12, toe 2 cm short of the riser.
  feet = torch.tensor([[[0.06, 0.1, 0.1715], [-0.12, -0.1, 0.0015]]])
  got = ground_under_soles_w(feet, torch.zeros(1, 2), hits, hit, FOOT)
  torch.testing.assert_close(got, torch.tensor([[0.17, 0.0]]))


def test_the_footprint_turns_with_the_sole():
  hits = _step_edge_hits()
  hit = torch.ones(hits.shape[:2], dtype=torch.bool)
  # 8 cm before the edge, in the air: a sole along x reaches over it, one turned 90 deg not.
  feet = torch.tensor([[[-0.08, 0.1, 0.2], [-0.08, -0.1, 0.2]]])
  got = ground_under_soles_w(feet, torch.tensor([[0.0, math.pi / 2]]), hits, hit, FOOT)
  torch.testing.assert_close(got, torch.tensor([[0.17, 0.0]]))


def test_terrain_above_the_sole_is_not_under_it():
  hits = _step_edge_hits()
  hit = torch.ones(hits.shape[:2], dtype=torch.bool)
  # Standing on the lower tread, its footprint over the riser: the rays past it are the next
  # tread's, 17 cm above the sole, so not under it; in the air at 0.16 m they are.
  feet = torch.tensor([[[-0.08, 0.1, 0.0015], [-0.08, -0.1, 0.16]]])
  got = ground_under_soles_w(feet, torch.zeros(1, 2), hits, hit, FOOT)
  torch.testing.assert_close(got, torch.tensor([[0.0, 0.17]]))


def test_misses_are_not_ground():
  hits = _step_edge_hits()
  hit = hits[..., 0] < 0  # only the lower tread's rays hit
  # Left: sole over x in [-0.12, 0.08], two hit rows; right: over misses only.
  feet = torch.tensor([[[-0.02, 0.1, 0.0], [0.5, -0.1, 0.0]]])
  got = ground_under_soles_w(feet, torch.zeros(1, 2), hits, hit, FOOT)
  assert got[0, 0] == 0.0 and torch.isnan(got[0, 1])


# The term on the real env: 2 robots reset standing on the flights of a 17 cm staircase.


@pytest.fixture(scope="module")
def stairs_env(one_staircase_cfg):
  from faststair.engines import make_env

  cfg = one_staircase_cfg(0.17, play=True, num_envs=2, tread=0.30)
  env = make_env(cfg, "cpu", engine="mujoco", threads=1)
  env.reset()
  # The reset drops the robots a few cm above the treads: let them land holding the default
  # pose (zero actions) for 0.6 s.
  for _ in range(30):
    env.step(torch.zeros(env.num_envs, env.action_manager.total_action_dim))
  yield env
  env.close()


def _sole_heights(env) -> torch.Tensor:
  """Each sole site's height over the highest scanned ground under it ``[B, 2]``."""
  cmd = env.command_manager.get_term("foothold")
  feet = cmd.feet_w()
  yaw = yaw_of_quat(cmd.robot.data.site_quat_w[:, cmd.site_ids])
  scan = env.scene[cmd.cfg.sensor_name].data
  ground = ground_under_soles_w(
    feet, yaw, scan.hit_pos_w, scan.distances >= 0, cmd.planner_cfg.foot_size
  )
  return feet[..., 2] - ground, ground


def test_standing_feet_are_on_the_ground_of_their_own_step(stairs_env):
  height, ground = _sole_heights(stairs_env)
  assert torch.all(height.abs() < TOUCH), height
  # The robots stand on the flight, not at its foot: the ground is a step up or more.
  assert torch.all(ground > 0.1), ground


@pytest.mark.parametrize("radius", [0.02, 0.106, 0.3])
def test_the_ray_window_holds_every_ray_near_a_point(stairs_env, radius):
  cmd = stairs_env.command_manager.get_term("foothold")
  scan = stairs_env.scene[cmd.cfg.sensor_name].data
  gen = torch.Generator().manual_seed(0)
  # Points over the whole map and past its edges (the map spans 1.8 m x 1.2 m about the base).
  base = stairs_env.scene["robot"].data.root_link_pos_w
  spread = torch.tensor([2.4, 1.8, 0.0])
  points = base[:, None] + (torch.rand(2, 64, 3, generator=gen) - 0.5) * spread
  near = (scan.hit_pos_w[:, None, :, :2] - points[:, :, None, :2]).norm(dim=-1) <= radius
  assert near.any(), "no ray near any point: the check checked nothing"

  def covered(window: torch.Tensor) -> torch.Tensor:  # [B, P]: every near ray in the window
    inside = torch.zeros_like(near)
    inside.scatter_(2, window, True)
    return (inside | ~near).all(-1)

  window = cmd.rays_near(points, radius)  # [B, P, K]
  k = {0.02: 0, 0.106: 2, 0.3: 6}[radius]  # floor(r / 5 cm + 1/2), by hand
  assert window.shape == (2, 64, (2 * k + 1) ** 2)
  assert torch.all(covered(window)), "a ray near a point is outside its window"
  if k > 0:  # and the window is the smallest that does: one ring less misses a near ray
    smaller = cmd.rays_near(points, (k - 0.5) * cmd.planner_cfg.resolution - 1e-3)
    assert smaller.shape[-1] == (2 * k - 1) ** 2
    assert not torch.all(covered(smaller))


def test_the_term_is_the_one_of_every_ray(stairs_env):
  """The term tests only the rays near the soles: the same as over all of them."""
  cmd = stairs_env.command_manager.get_term("foothold")
  h, _ = _sole_heights(stairs_env)  # over every ray of the scan
  phase = torch.remainder(cmd.phase + cmd.freq * stairs_env.step_dt, 1.0)
  progress = 2.0 * torch.remainder(phase, 0.5)
  target = feet_phase_target_height(progress, phase < 0.5, APEX)
  want = feet_phase_exp(h, target, SIGMA)
  torch.testing.assert_close(feet_phase_height_exp(stairs_env), want, atol=0, rtol=0)


@pytest.mark.parametrize("phase", [0.0, 0.125, 0.25, 0.5, 0.75, 0.875])
def test_a_standing_robot_scores_the_swing_target_alone(stairs_env, phase):
  cmd = stairs_env.command_manager.get_term("foothold")
  saved = cmd.phase.clone(), cmd.swing_left.clone()
  try:
    # The term scores the clock at the end of the step, phi + f dt: set it one step earlier.
    cmd.phase = torch.remainder(phase - cmd.freq * stairs_env.step_dt, 1.0)
    cmd.swing_left = cmd.phase < 0.5
    got = feet_phase_height_exp(stairs_env)
  finally:
    cmd.phase, cmd.swing_left = saved
  swing = APEX * _bezier(1 - abs(2 * (2 * (phase % 0.5)) - 1))
  # By hand from the measured heights: the clock's swing foot (left for phase < 1/2) misses
  # the bump, the stance foot 0.
  h, _ = _sole_heights(stairs_env)
  left = phase < 0.5
  e_l = h[:, 0] - (swing if left else 0.0)
  e_r = h[:, 1] - (0.0 if left else swing)
  torch.testing.assert_close(got, torch.exp(-(e_l**2 + e_r**2) / SIGMA), atol=1e-5, rtol=0)
  # Both feet stand (|height| < TOUCH): the swing target's miss is nearly the whole error.
  low = math.exp(-((swing + TOUCH) ** 2 + TOUCH**2) / SIGMA)
  high = math.exp(-(max(swing - TOUCH, 0.0) ** 2) / SIGMA)
  assert torch.all((low <= got) & (got <= high)), (got, low, high)
  if phase % 0.5 == 0.25:  # mid-swing: well short of 1
    assert torch.all(got < 0.55)


@pytest.mark.parametrize(
  ("command_x", "travel_std"), [(0.0, 0.5), (0.6, 0.5), (0.6, 0.25), (0.3, 0.5)]
)
def test_the_travel_gate_by_hand(stairs_env, command_x, travel_std):
  twist = stairs_env.command_manager.get_term("twist")
  saved = twist.vel_command_b.clone()
  try:
    twist.vel_command_b[:] = torch.tensor([command_x, 0.0, 0.0])
    got = feet_phase_travel_exp(stairs_env, travel_std=travel_std)
    plain = feet_phase_height_exp(stairs_env)
  finally:
    twist.vel_command_b[:] = saved
  # By hand: the base's planar velocity in its yaw frame against the command (x, 0).
  data = stairs_env.scene["robot"].data
  v = world_to_yaw_xy(data.root_link_lin_vel_w[:, :2], yaw_of_quat(data.root_link_quat_w))
  error = (command_x - v[:, 0]) ** 2 + v[:, 1] ** 2
  torch.testing.assert_close(got, plain * torch.exp(-error / travel_std**2), atol=1e-6, rtol=1e-5)
  if command_x == 0.6:  # the robots barely move (< 0.3 m/s): most of the term is withheld
    assert torch.all(v.norm(dim=1) < 0.3), v
    assert torch.all(got < plain * math.exp(-(0.3**2) / travel_std**2))
