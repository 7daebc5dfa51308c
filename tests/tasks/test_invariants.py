"""Invariants of the stair task under mjlab's step order, stepping the real env (CPU), on both
engines (mjlab's MuJoCo Warp and the MuJoCo C engine).

mjlab's `ManagerBasedRlEnv.step`: physics, terminations, rewards, auto-reset (`reset(env_ids)`
of every manager), `forward()`, `command_manager.compute` (dt = 0 for the reset envs),
`sim.sense()`, observations. These tests hold every stateful term to it: re-initialised on
both reset paths, untouched for the other envs, and nothing reads the previous step's rays.
"""

from __future__ import annotations

import math

import pytest
import torch

from faststair.engines import make_env
from faststair.perception.map_obs import relative_map
from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.stairs_env_cfg import stairs_env_cfg
from faststair.tasks.walk_levers import WalkLevers
from faststair.terrain.generators import SUB_TERRAINS
from faststair.utils.frames import yaw_to_world_xy

NUM_ENVS = 4
RESET = torch.tensor([0, 2])
KEPT = torch.tensor([1, 3])
ENGINES = ("mjlab", "mujoco")


@pytest.fixture(scope="module", params=ENGINES)
def env(one_staircase_cfg, request):
  """The training config (stage 1 with the recipe's walk levers, as `train` builds it) on
  17 x 30 cm stairs, actor noise and dropout off so its map can be compared with a fresh cast,
  no pushes; on each engine."""
  cfg = WalkLevers().apply(
    one_staircase_cfg(0.17, play=False, num_envs=NUM_ENVS, tread=0.30, num_cols=2)
  )
  cfg.observations["actor"].enable_corruption = False
  cfg.observations["actor"].terms["elevation_map"].params["drop_prob"] = 0.0
  for name in ("push_robot", "force_impulse"):
    cfg.events.pop(name, None)
  env = make_env(cfg, "cpu", engine=request.param)
  env.reset()
  yield env
  env.close()


def _actions(env, scale=0.2, seed=0):
  g = torch.Generator().manual_seed(seed)
  return scale * torch.randn(env.num_envs, env.action_manager.total_action_dim, generator=g)


def _run_in(env, steps: int = 12) -> None:
  """From a full reset, a few steps so the clocks are mid-stride and the feet have left their
  reset spots (each test starts from a reset: the module's env keeps no test's leftovers)."""
  env.reset()
  for i in range(steps):
    env.step(_actions(env, seed=i))


def _term_values(env, name: str) -> torch.Tensor:
  """The raw (unweighted) value of reward term `name` in the last step ``[B]``."""
  rm = env.reward_manager
  idx = rm.active_terms.index(name)
  return rm._step_reward[:, idx] / rm._term_cfgs[idx].weight


def _kick(env, ids: torch.Tensor, speed: float = 2.0, shift: float = 1.5) -> None:
  """Move robots `ids` `shift` metres along x and give them a fast world velocity, so a reset
  that keeps the old location or velocity shows."""
  robot = env.scene["robot"]
  pose = robot.data.root_link_pose_w[ids].clone()
  pose[:, 0] += shift
  robot.write_root_link_pose_to_sim(pose, env_ids=ids)
  vel = torch.zeros(len(ids), 6)
  vel[:, 0] = speed
  robot.write_root_link_velocity_to_sim(vel, env_ids=ids)
  env.sim.forward()
  env.sim.sense()  # the map at the new place, for a reference observation


def _fresh_cast(env) -> torch.Tensor:
  """The elevation map cast again now, at the current pose ``[B, H, W]``. Clone what the step
  produced before calling this: the command re-plans from this cast (as the observations
  would after it), so that the next step's rewards find a plan of the current state."""
  env.sim.sense()
  cmd = env.command_manager.get_term("foothold")
  cmd.ensure_planned()
  return cmd.sensor_heights()


def _map_slice(env, obs: dict, group: str) -> torch.Tensor:
  om = env.observation_manager
  names = om.active_terms[group]
  dims = [d[0] for d in om.group_obs_term_dim[group]]
  start = sum(dims[: names.index("elevation_map")])
  return obs[group][:, start : start + dims[names.index("elevation_map")]]


def _snapshot(env) -> dict:
  cmd = env.command_manager.get_term("foothold")
  return {k: getattr(cmd, k).clone() for k in ("phase", "swing_left", "lift_off_w")}


def _check_reinitialised(env, before: dict, reset: torch.Tensor, kept: torch.Tensor) -> None:
  cmd = env.command_manager.get_term("foothold")
  feet = cmd.feet_w()
  # Reset envs: the clock at its start, a left lift-off from where the left sole now is, and
  # the reference next to it (the first 20 ms of a swing).
  assert (cmd.phase[reset] == 0).all()
  assert cmd.swing_left[reset].all()
  torch.testing.assert_close(cmd.lift_off_w[reset], feet[reset, 0])
  assert (torch.linalg.norm(cmd.desired_w[reset] - feet[reset, 0], dim=-1) < 0.05).all()
  # The other envs: their clock advanced by f dt, their lift-off kept unless the clock
  # handed the swing over in this step.
  expected = torch.remainder(before["phase"][kept] + cmd.freq[kept] * env.step_dt, 1.0)
  torch.testing.assert_close(cmd.phase[kept], expected)
  same_swing = cmd.swing_left[kept] == before["swing_left"][kept]
  torch.testing.assert_close(
    cmd.lift_off_w[kept][same_swing], before["lift_off_w"][kept][same_swing]
  )


def test_auto_reset_reinitialises_every_stateful_term(env):
  _run_in(env)
  _kick(env, RESET)
  before = _snapshot(env)
  robot = env.scene["robot"]
  # A swing peak no real swing reaches, on every foot: what a reset must not carry over.
  swing = env.reward_manager.get_term_cfg("foot_swing_height").func
  swing.peak_heights[:] = 5.0
  # Force a time-out of RESET in the next step: mjlab's auto-reset path inside step().
  env.episode_length_buf[RESET] = env.max_episode_length
  # The map where the kick put the robots (update_history: computed anew, not the cache).
  obs_old = env.observation_manager.compute(update_history=True)
  obs, *_ = env.step(_actions(env, seed=99))
  assert (env.episode_length_buf[RESET] == 0).all() and (env.episode_length_buf[KEPT] > 0).all()
  _check_reinitialised(env, before, RESET, KEPT)
  assert (swing.peak_heights[RESET] < 1.0).all()  # cleared, then at most this step's swing
  assert (swing.peak_heights[KEPT] == 5.0).any()  # the other envs' feet that did not land

  # The first map of the new episode is of where the reset put the robot, not of where it was:
  # the two differ (a flight 1.5 m away), and the observation the step returned is the former.
  cmd = env.command_manager.get_term("foothold")
  planned = cmd.heights_w.clone()
  got = _map_slice(env, obs, "actor")[RESET]
  assert float((got - _map_slice(env, obs_old, "actor")[RESET]).abs().max()) > 0.05
  fresh = _fresh_cast(env)
  torch.testing.assert_close(planned, fresh, equal_nan=True, atol=0.01, rtol=0)
  want = relative_map(fresh, robot.data.root_link_pos_w[:, 2], cmd.stance_sole_z()).flatten(1)
  torch.testing.assert_close(got, want[RESET], atol=0.01, rtol=0)

  # Penalties with memory: the first step of an episode carries no spike from the reset.
  acc_term = env.reward_manager.get_term_cfg("base_lin_acc_l2").func
  torch.testing.assert_close(acc_term._prev[RESET], robot.data.root_link_lin_vel_w[RESET])
  env.step(_actions(env, seed=100))
  rate = _term_values(env, "torque_rate_l2")
  assert (rate[RESET] == 0).all() and (rate[KEPT] > 0).all()
  # The base of a robot that fell from 2 m/s to a standing reset would show ~(2 / 0.02)^2.
  assert (_term_values(env, "base_lin_acc_l2")[RESET] < 0.25 * (2.0 / env.step_dt) ** 2).all()


def test_explicit_reset_reinitialises_only_its_envs(env):
  _run_in(env, 7)
  _kick(env, RESET)
  before = _snapshot(env)
  swing = env.reward_manager.get_term_cfg("foot_swing_height").func
  swing.peak_heights[:] = 5.0
  env.reset(env_ids=RESET)
  assert (swing.peak_heights[RESET] == 0).all() and (swing.peak_heights[KEPT] == 5.0).all()
  cmd = env.command_manager.get_term("foothold")
  feet = cmd.feet_w()
  assert (cmd.phase[RESET] == 0).all() and cmd.swing_left[RESET].all()
  torch.testing.assert_close(cmd.lift_off_w[RESET], feet[RESET, 0])
  # env.reset(env_ids) advances nobody else's clock.
  torch.testing.assert_close(cmd.phase[KEPT], before["phase"][KEPT])
  torch.testing.assert_close(cmd.lift_off_w[KEPT], before["lift_off_w"][KEPT])
  # Then a normal step advances everyone, the reset envs from phi = 0.
  before = _snapshot(env)
  env.step(_actions(env, seed=5))
  assert (env.episode_length_buf > 0).all()  # nobody was reset in this step
  expected = torch.remainder(before["phase"] + cmd.freq * env.step_dt, 1.0)
  torch.testing.assert_close(cmd.phase, expected)
  rate = _term_values(env, "torque_rate_l2")
  assert (rate[RESET] == 0).all() and (rate[KEPT] > 0).all()


def test_maps_and_plans_are_of_the_current_pose_at_speed(env):
  _run_in(env, 2)
  robot = env.scene["robot"]
  cmd = env.command_manager.get_term("foothold")
  for i in range(6):
    # 1.6 m/s forward along each robot's heading: 3.2 cm per control step.
    vel = torch.zeros(NUM_ENVS, 6)
    vel[:, :2] = yaw_to_world_xy(torch.tensor([1.6, 0.0]), robot.data.heading_w)
    robot.write_root_link_velocity_to_sim(vel)
    obs, *_ = env.step(_actions(env, scale=0.05, seed=i))
    # What the step produced: the planner's map, target and reference, and the observations.
    planned = {k: getattr(cmd, k).clone() for k in ("heights_w", "target_w", "desired_w")}
    fresh = _fresh_cast(env)
    diff = (planned["heights_w"] - fresh).nan_to_num(0.0).abs()
    assert torch.equal(torch.isnan(planned["heights_w"]), torch.isnan(fresh))
    assert float(diff.max()) < 0.01, f"planner map {float(diff.max()):.3f} m off a fresh cast"
    cmd.replan()  # from the fresh cast: the step's plan must be the same one
    torch.testing.assert_close(planned["target_w"], cmd.target_w, atol=0.01, rtol=0)
    torch.testing.assert_close(planned["desired_w"], cmd.desired_w, atol=0.01, rtol=0)
    base = robot.data.root_link_pos_w
    want = relative_map(fresh, base[:, 2], cmd.stance_sole_z()).flatten(1)
    for group in ("actor", "critic"):
      got = _map_slice(env, obs, group)
      assert float((got - want).abs().max()) < 0.01, group


def test_reading_the_plan_before_this_steps_cast_is_an_error(env):
  """A task whose observations never read the planner would first read it in the next step's
  rewards, from a map cast one step of motion ago: refused, not silently stale."""
  _run_in(env, 2)
  cmd = env.command_manager.get_term("foothold")
  env.sim.step()  # physics moves on ...
  env.scene.update(env.physics_dt)
  env.command_manager.compute(dt=env.step_dt)  # ... the clock too, and no cast follows
  with pytest.raises(RuntimeError, match="before this step's ray cast"):
    _ = cmd.target_w
  env.reset()


def test_clock_does_not_advance_for_envs_reset_with_dt_zero(env):
  _run_in(env, 3)
  cmd = env.command_manager.get_term("foothold")
  env.episode_length_buf[:] = env.max_episode_length
  env.step(_actions(env))
  assert (cmd.phase == 0).all()
  env.step(_actions(env))
  torch.testing.assert_close(cmd.phase, cmd.freq * env.step_dt)


def test_torques_are_in_joint_order_where_joint_order_is_read(env):
  """qfrc_actuator[:, j] is the force of the actuator that drives joint j (actuator_force is
  in actuator order, which on the G1 is not the joint order), and the critic's torques are
  qfrc_actuator, in the order of its joint positions and velocities."""
  _run_in(env, 2)
  robot = env.scene["robot"]
  model = env.sim.mj_model
  joint_of_actuator = model.actuator_trnid[:, 0]
  dof = torch.as_tensor(model.jnt_dofadr[joint_of_actuator])
  order = dof - int(robot.indexing.joint_v_adr[0])  # joint index of each actuator
  assert not torch.equal(order, torch.arange(len(order)))  # the orders differ on the G1
  data = robot.data
  torch.testing.assert_close(
    data.qfrc_actuator[:, order], data.actuator_force, atol=1e-4, rtol=1e-4
  )
  om = env.observation_manager
  names = om.active_terms["critic"]
  dims = [d[0] for d in om.group_obs_term_dim["critic"]]
  start = sum(dims[: names.index("joint_torques")])
  critic = env.observation_manager.compute()["critic"][
    :, start : start + dims[names.index("joint_torques")]
  ]
  torch.testing.assert_close(critic, 1e-2 * data.qfrc_actuator, atol=1e-5, rtol=1e-5)


def test_dcm_uses_the_whole_body_com(env, monkeypatch):
  """The planner's CoM is the mass-weighted mean of the body CoMs, its velocity MuJoCo's
  subtree_linvel, and `replan` reads them (not the pelvis link's CoM)."""
  from faststair.tasks.mdp import foothold_command

  _run_in(env, 1)
  robot = env.scene["robot"]
  root = robot.indexing.root_body_id
  com, _ = foothold_command.whole_body_com_w(robot)
  mass = robot.data.model.body_mass[:, robot.data.indexing.body_ids]
  weighted = (mass[..., None] * robot.data.body_com_pos_w).sum(1) / mass.sum(-1, keepdim=True)
  torch.testing.assert_close(com, weighted, atol=1e-5, rtol=0)
  assert (torch.linalg.norm(com - robot.data.root_com_pos_w, dim=-1) > 0.01).all()
  impl, calls = foothold_command.whole_body_com_w, []

  def spy(r):
    calls.append(r)
    return impl(r)

  monkeypatch.setattr(foothold_command, "whole_body_com_w", spy)
  for i in range(3):
    env.step(_actions(env, scale=0.3, seed=40 + i))
    _, vel = impl(robot)
    want = robot.data.data.subtree_linvel[:, root]
    assert float(torch.linalg.norm(want, dim=-1).min()) > 0.0
    torch.testing.assert_close(vel, want, atol=1e-4, rtol=1e-4)
    assert float(torch.linalg.norm(robot.data.root_com_lin_vel_w - want, dim=-1).max()) > 1e-3
  assert len(calls) == 3  # one plan per step, from the whole-body CoM


@pytest.fixture(scope="module", params=ENGINES)
def all_terrains_env(request):
  """Every training terrain type, one column each, three difficulty rows up to 25 cm stairs;
  zero actions, no pushes: what a freshly spawned robot meets; on each engine."""
  from mjlab.sensor import ContactMatch, ContactSensorCfg

  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN)
  cfg.scene.num_envs = 12
  cfg.seed = 3
  gen = cfg.scene.terrain.terrain_generator
  gen.seed = 3
  for sub in gen.sub_terrains.values():
    sub.proportion = 1.0 / len(gen.sub_terrains)
  gen.num_rows, gen.num_cols = 3, len(gen.sub_terrains)
  cfg.scene.terrain.max_init_terrain_level = 2
  for name in ("push_robot", "force_impulse"):
    cfg.events.pop(name, None)
  cfg.scene.sensors = (
    *cfg.scene.sensors,
    ContactSensorCfg(
      name="non_sole_contact",
      primary=ContactMatch(
        mode="body", pattern=r".*", entity="robot", exclude=(r".*_ankle_roll_link",)
      ),
      secondary=ContactMatch(mode="body", pattern="terrain"),
      fields=("found",),
      reduce="netforce",
      num_slots=1,
    ),
  )
  env = make_env(cfg, "cpu", engine=request.param)
  env.reset()
  yield env
  env.close()


def test_spawns_are_valid_on_every_terrain_type(all_terrains_env):
  env = all_terrains_env
  env.reset()
  terrain = env.scene.terrain
  assert tuple(env.cfg.scene.terrain.terrain_generator.sub_terrains) == SUB_TERRAINS
  assert set(terrain.terrain_types.tolist()) == set(range(len(SUB_TERRAINS)))
  contact = env.scene["non_sole_contact"]
  zero = torch.zeros(env.num_envs, env.action_manager.total_action_dim)
  for _ in range(math.ceil(0.5 / env.step_dt)):
    _, _, terminated, timed_out, _ = env.step(zero)
    assert not (terminated | timed_out).any(), terrain.terrain_types[terminated | timed_out]
    touching = contact.data.found.reshape(env.num_envs, -1).any(-1)
    assert not touching.any(), terrain.terrain_types[touching]


def test_random_actions_on_every_terrain_type_stay_finite(all_terrains_env):
  env = all_terrains_env
  env.reset()
  cmd = env.command_manager.get_term("foothold")
  contact = env.scene["non_sole_contact"]
  touched = torch.zeros(env.num_envs, dtype=torch.bool)
  for i in range(200):
    obs, rew, *_ = env.step(_actions(env, scale=0.5, seed=i))
    touched |= contact.data.found.reshape(env.num_envs, -1).any(-1)
    for group, value in obs.items():
      assert torch.isfinite(value).all(), (group, i)
    assert torch.isfinite(rew).all(), i
    assert torch.isfinite(cmd.target_w).all() and torch.isfinite(cmd.desired_w).all(), i
    # mjlab zeroes non-finite reward terms before summing them: call each term itself.
    rm = env.reward_manager
    for name in rm.active_terms:
      term = rm.get_term_cfg(name)
      assert torch.isfinite(term.func(env, **term.params)).all(), (name, i)
  # Robots flailing for 4 s fall: the spawn test's contact sensor does see non-sole contacts.
  assert touched.any()
