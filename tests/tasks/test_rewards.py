"""Table I's 11 terms and the CPU recipe's gait-contact term, each on a scripted state against a
value computed by hand.

The functions are the ones the stair task wires (`stairs_env_cfg._rewards`); the state is
written by hand into a stand-in env (`scripted_env` in conftest), so every number below can
be checked with pencil and paper.
"""

from __future__ import annotations

import math

import pytest
import torch
from mjlab.envs import mdp as envs_mdp

from faststair.tasks import mdp
from faststair.tasks.stages import PRETRAIN, TABLE_I

B, J = 2, 4


def _zeros(*shape):
  return torch.zeros(*shape)


@pytest.fixture
def state():
  """Two robots standing still, 4 joints, base 0.75 m over the right (stance) sole."""
  feet = torch.tensor([[[0.0, 0.12, 0.10], [0.0, -0.12, 0.0]]] * B)
  return dict(
    root_link_pos_w=torch.tensor([[0.0, 0.0, 0.75]] * B),
    root_link_lin_vel_w=_zeros(B, 3),
    root_link_quat_w=torch.tensor([[1.0, 0.0, 0.0, 0.0]] * B),
    qfrc_actuator=_zeros(B, J),
    actuator_force=_zeros(B, J),
    joint_vel=_zeros(B, J),
    joint_acc=_zeros(B, J),
    projected_gravity_b=torch.tensor([[0.0, 0.0, -1.0]] * B),
    feet_w=feet,
    swing_left=torch.ones(B, dtype=torch.bool),
    desired_w=feet[:, 0].clone(),
    foot_forces=torch.tensor([[[0.0, 0.0, 300.0], [0.0, 0.0, 300.0]]] * B),
    twist=_zeros(B, 3),
    actions=dict(action=_zeros(B, J), prev_action=_zeros(B, J), prev_prev_action=_zeros(B, J)),
  )


def test_the_task_wires_the_functions_tested_here():
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  rewards = stairs_env_cfg(robot_spec("g1"), PRETRAIN).rewards
  wired = {
    "track_linear_velocity": mdp.track_planar_velocity_exp,
    "base_height_wrt_feet": mdp.base_height_wrt_feet_exp,
    "action_smoothness": envs_mdp.action_acc_l2,
    "joint_acc_l2": envs_mdp.joint_acc_l2,
    "joint_torques_l2": envs_mdp.joint_torques_l2,
    "torque_rate_l2": mdp.torque_rate_l2,
    "joint_power": mdp.joint_power_l1,
    "base_lin_acc_l2": mdp.base_lin_acc_l2,
    "projected_gravity_l2": envs_mdp.flat_orientation_l2,
    "feet_stumble": mdp.feet_stumble,
    "foothold": mdp.foothold_tracking_exp,
  }
  assert set(wired) == set(TABLE_I)
  for name, func in wired.items():
    assert rewards[name].func is func, name


def test_planar_velocity_tracking_lets_a_robot_climb_at_speed(state, scripted_env):
  # Climbing 17 x 30 cm stairs at the commanded 1.6 m/s, heading 30 deg: v_z = 1.6 * 17 / 30.
  yaw, v = math.radians(30.0), 1.6
  # Heading 30 deg, pitched 10 deg nose-up: the yaw frame ignores the pitch.
  half, pitch = yaw / 2, math.radians(10.0) / 2
  q_yaw = torch.tensor([math.cos(half), 0.0, 0.0, math.sin(half)])
  q_pitch = torch.tensor([math.cos(pitch), 0.0, -math.sin(pitch), 0.0])
  from mjlab.utils.lab_api.math import quat_mul

  state["root_link_quat_w"] = quat_mul(q_yaw[None], q_pitch[None]).expand(B, 4)
  state["root_link_lin_vel_w"] = torch.tensor(
    [[v * math.cos(yaw), v * math.sin(yaw), v * 0.17 / 0.30]] * B
  )
  state["twist"] = torch.tensor([[v, 0.0, 0.0]] * B)
  r = mdp.track_planar_velocity_exp(scripted_env(**state), std=0.5, command_name="twist")
  assert (r >= 0.99).all()
  # 0.3 m/s short of the command, sideways drift 0.4 m/s: exp(-(0.09 + 0.16) / 0.25) = e^-1.
  state["root_link_lin_vel_w"] = torch.tensor(
    [
      [
        (v - 0.3) * math.cos(yaw) - 0.4 * math.sin(yaw),
        (v - 0.3) * math.sin(yaw) + 0.4 * math.cos(yaw),
        0.9,
      ]
    ]
    * B
  )
  r = mdp.track_planar_velocity_exp(scripted_env(**state), std=0.5, command_name="twist")
  torch.testing.assert_close(r, torch.full((B,), math.exp(-1.0)))


def test_yaw_rate_tracking_ignores_the_rocking_mjlabs_term_counts(state, scripted_env):
  from mjlab.tasks.velocity import mdp as vel_mdp

  # Commanded 0.5 rad/s; robot 0 turns at 0.3 rad/s while rocking 1 rad/s in roll and pitch,
  # robot 1 turns as commanded, steady. std^2 = 0.5 (mjlab's).
  state["twist"] = torch.tensor([[0.6, 0.0, 0.5]] * B)
  state["root_link_ang_vel_b"] = torch.tensor([[1.0, -1.0, 0.3], [0.0, 0.0, 0.5]])
  env = scripted_env(**state)
  r = mdp.track_yaw_rate_exp(env, std=math.sqrt(0.5), command_name="twist")
  torch.testing.assert_close(r, torch.tensor([math.exp(-0.04 / 0.5), 1.0]))  # 0.923, 1
  # mjlab's kernel charges the rocking too: exp(-(0.04 + 1 + 1) / 0.5) = 0.017 for robot 0.
  theirs = vel_mdp.track_angular_velocity(env, std=math.sqrt(0.5), command_name="twist")
  torch.testing.assert_close(theirs, torch.tensor([math.exp(-2.04 / 0.5), 1.0]))


def test_base_height_over_the_stance_sole(state, scripted_env):
  # Stance is the right sole (z = 0) while the left swings: height 0.75, target 0.70, std 0.1.
  r = mdp.base_height_wrt_feet_exp(scripted_env(**state), target=0.70, std=0.1)
  torch.testing.assert_close(r, torch.full((B,), math.exp(-0.25)))
  state["swing_left"] = torch.zeros(B, dtype=torch.bool)  # stance now the left, z = 0.10
  r = mdp.base_height_wrt_feet_exp(scripted_env(**state), target=0.65, std=0.1)
  torch.testing.assert_close(r, torch.ones(B))


def test_action_smoothness_is_the_second_difference(state, scripted_env):
  state["actions"] = dict(
    action=torch.tensor([[1.0, 0.0, 0.0, 2.0]] * B),
    prev_action=torch.tensor([[0.5, 0.0, 0.0, 1.0]] * B),
    prev_prev_action=torch.tensor([[0.5, 0.0, 1.0, 0.0]] * B),
  )
  # a - 2 a' + a'' = (0.5, 0, 1, 0): 0.25 + 1 = 1.25.
  torch.testing.assert_close(envs_mdp.action_acc_l2(scripted_env(**state)), torch.full((B,), 1.25))


def test_joint_acc_and_torque_squares(state, scripted_env):
  from mjlab.managers.scene_entity_config import SceneEntityCfg

  state["joint_acc"] = torch.tensor([[3.0, 0.0, -4.0, 0.0]] * B)
  state["actuator_force"] = torch.tensor([[0.0, 10.0, 0.0, 0.0]] * B)
  env = scripted_env(**state)
  all_joints = SceneEntityCfg("robot", joint_names=None)
  all_joints.joint_ids = slice(None)
  all_joints.actuator_ids = slice(None)
  torch.testing.assert_close(envs_mdp.joint_acc_l2(env, all_joints), torch.full((B,), 25.0))
  torch.testing.assert_close(envs_mdp.joint_torques_l2(env, all_joints), torch.full((B,), 100.0))


def _one_joint_moves_another_carries_torque(state):
  # Joint 1 moves at 2 rad/s without torque; joint 2 holds 10 N m without moving. In actuator
  # order (reversed here; on the G1 too the orders differ) joint 2's torque sits at index 1,
  # where joint order has the moving joint: a product across joints would read 20 W.
  state["joint_vel"] = torch.tensor([[0.0, 2.0, 0.0, 0.0]] * B)
  state["qfrc_actuator"] = torch.tensor([[0.0, 0.0, 10.0, 0.0]] * B)
  state["actuator_force"] = torch.tensor([[0.0, 10.0, 0.0, 0.0]] * B)
  return state


def test_joint_power_multiplies_each_joint_by_its_own_torque(state, scripted_env):
  env = scripted_env(**_one_joint_moves_another_carries_torque(state))
  torch.testing.assert_close(mdp.joint_power_l1(env), torch.zeros(B))
  state["joint_vel"] = torch.tensor([[0.0, 2.0, -3.0, 0.0]] * B)
  # |10 * -3| = 30 W, nothing from joint 1.
  torch.testing.assert_close(mdp.joint_power_l1(scripted_env(**state)), torch.full((B,), 30.0))


def test_torque_rate_is_zero_on_an_episodes_first_step_then_the_squared_rate(state, scripted_env):
  from types import SimpleNamespace as NS

  env = scripted_env(**_one_joint_moves_another_carries_torque(state))
  term = mdp.torque_rate_l2(NS(params={}), env)
  term.reset(torch.arange(B))
  torch.testing.assert_close(term(env), torch.zeros(B))  # no previous torque this episode
  state["qfrc_actuator"] = torch.tensor([[0.0, 1.0, 13.0, 0.0]] * B)
  # (1 N m and 3 N m in 20 ms)^2: 50^2 + 150^2 = 25000.
  torch.testing.assert_close(term(scripted_env(**state)), torch.full((B,), 25000.0))
  term.reset(torch.tensor([0]))
  state["qfrc_actuator"] = torch.tensor([[0.0, 1.0, 12.0, 0.0]] * B)
  # Robot 0 starts a new episode (0); robot 1 goes on: (1 N m / 20 ms)^2 = 2500.
  torch.testing.assert_close(term(scripted_env(**state)), torch.tensor([0.0, 2500.0]))


def test_base_lin_acc_starts_from_the_reset_velocity(state, scripted_env):
  from types import SimpleNamespace as NS

  # The reset wrote qvel = (0.5, 0, 0) while the derived velocity still holds the previous
  # episode's 2 m/s (mjlab resets reward terms before its forward()).
  state["qvel"] = torch.tensor([[0.5, 0.0, 0.0, 0.0, 0.0, 0.0]] * B)
  state["root_link_lin_vel_w"] = torch.tensor([[2.0, 0.0, 0.0]] * B)
  env = scripted_env(**state)
  term = mdp.base_lin_acc_l2(NS(params={}), env)
  term.reset(torch.arange(B))
  # One 20 ms step later the base moves at (0.6, 0, -0.1): a = (5, 0, -5) m/s^2, |a|^2 = 50.
  state["root_link_lin_vel_w"] = torch.tensor([[0.6, 0.0, -0.1]] * B)
  torch.testing.assert_close(term(scripted_env(**state)), torch.full((B,), 50.0))


def test_projected_gravity_penalises_tilt(state, scripted_env):
  tilt = math.radians(10.0)
  state["projected_gravity_b"] = torch.tensor([[math.sin(tilt), 0.0, -math.cos(tilt)]] * B)
  torch.testing.assert_close(
    envs_mdp.flat_orientation_l2(scripted_env(**state)), torch.full((B,), math.sin(tilt) ** 2)
  )


def test_feet_stumble_counts_feet_pushed_sideways(state, scripted_env):
  # Left foot: 300 N horizontal against 50 N vertical (a toe on a riser); right foot normal.
  state["foot_forces"] = torch.tensor([[[300.0, 0.0, 50.0], [10.0, 0.0, 300.0]]] * B)
  torch.testing.assert_close(mdp.feet_stumble(scripted_env(**state)), torch.ones(B))


def test_foothold_reward_is_exp_of_minus_ten_times_the_distance(state, scripted_env):
  # The swing (left) sole 3-4-0 cm off its reference: 5 cm, exp(-0.5).
  state["desired_w"] = state["feet_w"][:, 0] + torch.tensor([0.03, 0.04, 0.0])
  r = mdp.foothold_tracking_exp(scripted_env(**state))
  torch.testing.assert_close(r, torch.full((B,), math.exp(-0.5)))


def test_gait_contact_counts_the_feet_that_agree_with_the_clock(state, scripted_env):
  # Robot 0 steps with the clock (left foot up in mid left swing), robot 1 stands on both feet.
  state["twist"] = torch.tensor([[0.5, 0.0, 0.0]] * B)
  state["phase"] = torch.full((B,), 0.25)  # half-way through the left swing
  state["foot_found"] = torch.tensor([[0.0, 2.0], [1.0, 3.0]])
  r = mdp.gait_contact_phase_match(scripted_env(**state))
  torch.testing.assert_close(r, torch.tensor([1.0, 0.5]))
  # 0.02 into the half cycle is 4 % of the swing, inside the 15 % double-support band: a swing
  # foot still down agrees; at 0.48 (96 %) too. The stance foot in the air never agrees.
  state["phase"] = torch.tensor([0.02, 0.48])
  state["foot_found"] = torch.tensor([[1.0, 1.0], [1.0, 0.0]])
  r = mdp.gait_contact_phase_match(scripted_env(**state))
  torch.testing.assert_close(r, torch.tensor([1.0, 0.5]))
  # The right foot's swing (phi >= 1/2): its contact is now the wrong one.
  state["phase"] = torch.full((B,), 0.75)
  state["swing_left"] = torch.zeros(B, dtype=torch.bool)
  state["foot_found"] = torch.tensor([[0.0, 2.0], [2.0, 0.0]])
  r = mdp.gait_contact_phase_match(scripted_env(**state))
  torch.testing.assert_close(r, torch.tensor([0.0, 1.0]))


def test_gait_contact_ignores_the_twist_command(state, scripted_env):
  # The clock runs under a zero command too (a step in place, as the foothold term asks): the
  # same contacts score the same with the twist at zero as at 0.5 m/s.
  state["phase"] = torch.full((B,), 0.25)
  state["foot_found"] = torch.tensor([[0.0, 1.0], [1.0, 1.0]])
  scores = []
  for twist in ([0.0, 0.0, 0.0], [0.5, 0.0, 0.3]):
    state["twist"] = torch.tensor([twist] * B)
    scores.append(mdp.gait_contact_phase_match(scripted_env(**state)))
  torch.testing.assert_close(scores[0], torch.tensor([1.0, 0.5]))
  torch.testing.assert_close(scores[1], scores[0])


def test_gait_contact_is_added_only_with_a_weight():
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import (
    GAIT_CONTACT_TERM,
    add_gait_contact_reward,
    stairs_env_cfg,
  )
  from faststair.utils.errors import FastStairInputError

  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN)
  assert GAIT_CONTACT_TERM not in add_gait_contact_reward(cfg, 0.0).rewards
  term = add_gait_contact_reward(cfg, 0.5).rewards[GAIT_CONTACT_TERM]
  assert (term.func, term.weight) == (mdp.gait_contact_phase_match, 0.5)
  for bad in (-0.1, 11.0, float("nan")):
    with pytest.raises(
      FastStairInputError, match=rf"--gait-contact-weight must be in \[0, 10\], got {bad}"
    ):
      add_gait_contact_reward(cfg, bad)
