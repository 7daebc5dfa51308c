"""The stair task on mjlab (CPU, a handful of envs): builds, steps, and its planner behaves."""

import math

import pytest
import torch

from faststair.planner import cell_index
from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN, TABLE_I
from faststair.tasks.stairs_env_cfg import (
  ACTOR_TERMS,
  CRITIC_EXTRA_TERMS,
  DISTURBANCE_EVENTS,
  scale_disturbances,
  stairs_env_cfg,
)
from faststair.utils.frames import world_to_yaw_xy

NUM_ENVS = 4


@pytest.fixture(scope="module")
def env(one_staircase_cfg):
  """Stage 1 (training config) on 17 x 30 cm stairs, robots placed on the flights: a 5-cell
  foot fits a 6-cell tread in two places."""
  from mjlab.envs import ManagerBasedRlEnv

  cfg = one_staircase_cfg(0.17, play=False, num_envs=NUM_ENVS, tread=0.30, num_cols=2)
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  env.reset()
  yield env
  env.close()


def step(env, n, scale=0.3, seed=0):
  g = torch.Generator().manual_seed(seed)
  out = []
  for _ in range(n):
    a = scale * torch.randn(NUM_ENVS, env.action_manager.total_action_dim, generator=g)
    out.append(env.step(a))
  return out


def test_steps_without_nan(env):
  for obs, rew, *_ in step(env, 15):
    assert all(torch.isfinite(v).all() for v in obs.values())
    assert torch.isfinite(rew).all()


def test_observation_layout(env):
  om = env.observation_manager
  assert tuple(om.active_terms["actor"]) == ACTOR_TERMS
  assert tuple(om.active_terms["critic"]) == ACTOR_TERMS + CRITIC_EXTRA_TERMS
  joints = env.action_manager.total_action_dim
  assert joints == 29
  dims = dict(zip(om.active_terms["actor"], om.group_obs_term_dim["actor"], strict=True))
  expected = dict(
    command=3,
    base_ang_vel=3,
    projected_gravity=3,
    joint_pos=joints,
    joint_vel=joints,
    actions=joints,
    gait_clock=2,
    elevation_map=37 * 25,
  )
  assert {k: v[0] for k, v in dims.items()} == expected
  assert om.group_obs_dim["actor"][0] == sum(expected.values()) == 1023
  extra = dict(zip(om.active_terms["critic"], om.group_obs_term_dim["critic"], strict=True))
  assert {k: extra[k][0] for k in CRITIC_EXTRA_TERMS} == dict(
    base_lin_vel=3,
    base_height=1,
    foot_contact_forces=6,
    joint_acc=joints,
    joint_torques=joints,
    foothold_target=6,
  )


def test_gait_clock_is_the_commands_and_what_the_actor_sees(env):
  cmd = env.command_manager.get_term("foothold")
  om = env.observation_manager
  names, dims = om.active_terms["actor"], [d[0] for d in om.group_obs_term_dim["actor"]]
  start = sum(dims[: names.index("gait_clock")])
  seen = []
  for seed in range(2):
    obs, _, terminated, truncated, _ = step(env, 1, seed=seed)[0]
    clock = obs["actor"][:, start : start + 2]
    torch.testing.assert_close(env.command_manager.get_command("foothold"), clock)
    seen.append((clock, terminated | truncated))
  # From one step to the next the clock the actor sees turns by 2 pi f dt: [sin, cos] of a
  # phase that advances at the env's stepping frequency f (the envs just reset excepted).
  (before, _), (after, done) = seen
  turned = torch.atan2(after[:, 0], after[:, 1]) - torch.atan2(before[:, 0], before[:, 1])
  turned = torch.remainder(turned, 2 * math.pi)
  # f in the task's range, so a clock that stood still (f = 0) would not pass either.
  assert (cmd.freq >= 1.0).all() and (cmd.freq <= 1.5).all() and (~done).any()
  expected = 2 * math.pi * cmd.freq * env.step_dt
  torch.testing.assert_close(turned[~done], expected[~done], atol=1e-4, rtol=0)


def test_elevation_map_is_the_planner_layout(env):
  cmd = env.command_manager.get_term("foothold")
  assert cmd.heights_w.shape == (NUM_ENVS, 37, 25)
  # On a staircase the map has several distinct levels, all multiples of the rise apart.
  levels = torch.unique(torch.round(cmd.heights_w[0] / 0.01))
  assert len(levels) >= 3


def test_targets_lie_on_the_map_and_on_treads(env):
  cmd = env.command_manager.get_term("foothold")
  robot = env.scene["robot"]
  on_tread, total = 0, 0
  planner = cmd.planner_cfg
  half_x, half_y = (s / 2 for s in planner.map_size)  # 0.9 m, 0.6 m
  fx, fy = (n // 2 for n in planner.foot_kernel)  # 2, 1: a 5 x 3 cell foot box
  env.reset()  # robots on the flights again, whatever the tests before did
  for _ in step(env, 20, scale=0.1, seed=1):
    # The planner's claim is for a robot on its feet: one that random actions tipped over
    # (tilt past ~37 deg) plans from a CoM near the ground.
    upright = (robot.data.projected_gravity_b[:, 2] < -0.8).tolist()
    base = robot.data.root_link_pos_w
    target_yaw = world_to_yaw_xy(cmd.target_w[:, :2] - base[:, :2], robot.data.heading_w)
    x, y = target_yaw[:, 0], target_yaw[:, 1]
    assert (x.abs() <= half_x + 1e-4).all() and (y.abs() <= half_y + 1e-4).all()
    assert cmd.valid.all()
    # The whole foot box around the target cell on one level.
    i, j = cell_index(planner, target_yaw)
    for e in range(NUM_ENVS):
      if not upright[e]:
        continue
      box = cmd.heights_w[e, max(i[e] - fx, 0) : i[e] + fx + 1, max(j[e] - fy, 0) : j[e] + fy + 1]
      on_tread += int(box.max() - box.min() < 0.01)
      total += 1
  assert total >= 60 and on_tread / total >= 0.9, (on_tread, total)


def test_table_i_terms_have_the_stage_1_weights(env):
  rm = env.reward_manager
  weights = dict(zip(rm.active_terms, (c.weight for c in rm._term_cfgs), strict=True))
  for term, row in TABLE_I.items():
    assert weights[term] == row[0], term


def test_foothold_reward_is_one_on_the_reference_and_decays(env):
  from faststair.tasks.mdp import foothold_tracking_exp

  cmd = env.command_manager.get_term("foothold")
  cmd.ensure_planned()  # then _desired_w is what the reward reads
  saved = cmd._desired_w.clone()
  try:
    cmd._desired_w = cmd.swing_foot_w().clone()
    torch.testing.assert_close(foothold_tracking_exp(env), torch.ones(NUM_ENVS))
    rewards = []
    for dist in (0.05, 0.1, 0.3):
      cmd._desired_w = cmd.swing_foot_w() + torch.tensor([dist, 0.0, 0.0])
      rewards.append(foothold_tracking_exp(env))
    torch.testing.assert_close(
      rewards[1], torch.full((NUM_ENVS,), float(torch.exp(torch.tensor(-1.0))))
    )
    assert (rewards[0] > rewards[1]).all() and (rewards[1] > rewards[2]).all()
  finally:
    cmd._desired_w = saved


def test_starts_when_the_world_origin_lies_inside_a_flight():
  import mujoco
  from mjlab.envs import ManagerBasedRlEnv
  from mjlab.scene import Scene

  from faststair.robots.registry import g1

  # mjlab's own soles (7 capsules a foot): the rest pose in the flight has the most contacts.
  cfg = stairs_env_cfg(g1(feet="capsules"), PRETRAIN, play=True)
  cfg.scene.num_envs = 1
  gen = cfg.scene.terrain.terrain_generator
  gen.num_rows = gen.num_cols = 1
  gen.seed = 8  # a flight under the origin: the G1's rest pose has 72 contacts
  model = Scene(cfg.scene, device="cpu").spec.compile()
  cfg.sim.mujoco.apply(model)
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  assert data.ncon > 70  # mjlab's rough G1 allocates 70 and would refuse to start
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  env.close()


def test_disturbances_scale_in_magnitude_not_in_timing():
  g1 = robot_spec("g1")
  full = stairs_env_cfg(g1, PRETRAIN)
  half = scale_disturbances(stairs_env_cfg(g1, PRETRAIN), 0.5)
  kick, kick_half = (c.events["push_robot"] for c in (full, half))
  assert kick_half.params["velocity_range"]["x"] == (-0.25, 0.25)  # mjlab's +-0.5 m/s
  assert kick_half.params["velocity_range"]["yaw"] == pytest.approx((-0.39, 0.39))
  assert kick_half.interval_range_s == kick.interval_range_s == (1.0, 3.0)
  impulse = half.events["force_impulse"].params
  assert impulse["force_range"] == (-30.0, 30.0) and impulse["torque_range"] == (-2.5, 2.5)
  assert impulse["cooldown_s"] == full.events["force_impulse"].params["cooldown_s"]
  none = scale_disturbances(stairs_env_cfg(g1, PRETRAIN), 0.0)
  assert not set(DISTURBANCE_EVENTS) & set(none.events)
  assert set(full.events) - set(none.events) == set(DISTURBANCE_EVENTS)
  same = scale_disturbances(stairs_env_cfg(g1, PRETRAIN), 1.0)
  assert same.events["push_robot"].params == kick.params
  with pytest.raises(ValueError, match="got 1.5"):
    scale_disturbances(full, 1.5)


def test_the_feet_contact_sensor_lists_the_feet_as_the_clock_does(env):
  # The gait-contact term reads contact column 0 as the left foot and 1 as the right one, the
  # foothold command's order (its foot sites): each column's body carries that foot's site.
  import mujoco

  from faststair.robots import robot_spec

  model = env.sim.mj_model
  sensor = env.scene["feet_ground_contact"]
  sites = robot_spec("g1").foot_sites
  assert len(sensor.primary_names) == len(sites) == 2
  for body, site in zip(sensor.primary_names, sites, strict=True):
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"robot/{site}")
    assert site_id >= 0, site
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.site_bodyid[site_id])
    assert name == f"robot/{body}"
