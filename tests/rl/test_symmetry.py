"""The left-right mirror of the G1 stair task (`faststair.rl.symmetry`): the joint mirror, each
observation term's mirror, the group layouts, and the mirrored state's observation."""

from __future__ import annotations

import math
import re

import pytest
import torch

from faststair.rl.symmetry import (
  MIRRORS,
  MirrorContext,
  SignedPerm,
  g1_joint_mirror,
  group_mirror,
)
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.stairs_env_cfg import ACTOR_TERMS, CRITIC_EXTRA_TERMS

MAP_SHAPE = (37, 25)
"""The planner's grid (H along x, W along y), `PlannerCfg().map_shape`."""


@pytest.fixture(scope="module")
def joints():
  return g1_joint_mirror()


@pytest.fixture(scope="module")
def ctx(joints):
  return MirrorContext(joints=joints, actions=joints, map_shape=MAP_SHAPE)


def test_the_planner_grid_is_the_one_the_tests_assume():
  from faststair.planner import PlannerCfg

  assert tuple(PlannerCfg().map_shape) == MAP_SHAPE


def test_the_joint_mirror_is_an_involution_swapping_every_left_right_pair(joints):
  assert len(joints.names) == 29
  n = joints.dim
  assert torch.equal(joints.perm[joints.perm], torch.arange(n))
  assert torch.equal(joints.sign * joints.sign[joints.perm], torch.ones(n))
  for name in joints.names:
    if name.startswith("left_"):
      assert joints.twin_of(name) == "right_" + name[5:]
    elif name.startswith("right_"):
      assert joints.twin_of(name) == "left_" + name[6:]
    else:
      assert joints.twin_of(name) == name
  centre = [n for n in joints.names if not n.startswith(("left_", "right_"))]
  assert centre == ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"]


@pytest.mark.parametrize(
  ("name", "twin", "sign"),
  [
    ("left_hip_pitch_joint", "right_hip_pitch_joint", 1.0),
    ("left_hip_roll_joint", "right_hip_roll_joint", -1.0),
    ("right_hip_yaw_joint", "left_hip_yaw_joint", -1.0),
    ("left_knee_joint", "right_knee_joint", 1.0),
    ("left_ankle_roll_joint", "right_ankle_roll_joint", -1.0),
    ("waist_yaw_joint", "waist_yaw_joint", -1.0),
    ("waist_roll_joint", "waist_roll_joint", -1.0),
    ("waist_pitch_joint", "waist_pitch_joint", 1.0),
    ("left_shoulder_pitch_joint", "right_shoulder_pitch_joint", 1.0),  # tilted axis
    ("left_shoulder_roll_joint", "right_shoulder_roll_joint", -1.0),
    ("left_elbow_joint", "right_elbow_joint", 1.0),
  ],
)
def test_hand_checked_joint_entries(joints, name, twin, sign):
  assert joints.twin_of(name) == twin
  assert joints.sign_of(name) == sign


def test_the_signs_read_off_the_axes_match_the_joint_names(joints):
  # Names, not axes: pitch-like joints (pitch, knee, elbow) keep the sign, roll and yaw flip.
  for name in joints.names:
    expected = 1.0 if re.search(r"pitch|knee|elbow", name) else -1.0
    assert re.search(r"pitch|knee|elbow|roll|yaw", name), name
    assert joints.sign_of(name) == expected, name


def test_the_default_pose_and_the_action_scale_are_symmetric(joints):
  """`q - q_0` and the actions ``(target - q_0) / scale`` mirror linearly only then."""
  from mjlab.asset_zoo.robots import G1_ACTION_SCALE, get_g1_robot_cfg
  from mjlab.utils.lab_api.string import resolve_matching_names_values

  def per_joint(values: dict[str, float], fill: float) -> torch.Tensor:
    out = torch.full((joints.dim,), fill)
    index, _, vals = resolve_matching_names_values(values, list(joints.names))
    out[index] = torch.tensor(vals)
    return out

  q0 = per_joint(get_g1_robot_cfg().init_state.joint_pos, 0.0)
  assert q0.abs().sum() > 0
  assert torch.allclose(joints(q0), q0)
  scale = per_joint(G1_ACTION_SCALE, math.nan)
  assert torch.isfinite(scale).all()
  assert torch.equal(scale[joints.perm], scale)


def test_a_reordered_mirror_is_the_same_mirror(joints):
  order = list(joints.names)[::-1]
  order[0], order[5] = order[5], order[0]
  other = joints.reordered(order)
  q = torch.randn(4, joints.dim)
  to_other = torch.tensor([joints.names.index(n) for n in order])
  assert torch.equal(other(q[:, to_other]), joints(q)[:, to_other])
  with pytest.raises(ValueError, match="names differ"):
    joints.reordered(order[:-1] + ["extra_joint"])


@pytest.mark.parametrize("name", sorted(MIRRORS))
def test_each_term_mirror_is_an_involution(ctx, name):
  mirror = MIRRORS[name](ctx)
  x = torch.randn(8, mirror.dim)
  assert torch.equal(mirror(mirror(x)), x)


def test_the_vector_mirrors(ctx):
  v = torch.tensor([[1.0, 2.0, 3.0]])
  assert MIRRORS["command"](ctx)(v).tolist() == [[1.0, -2.0, -3.0]]  # (v_x, v_y, w_z)
  assert MIRRORS["base_ang_vel"](ctx)(v).tolist() == [[-1.0, 2.0, -3.0]]
  assert MIRRORS["projected_gravity"](ctx)(v).tolist() == [[1.0, -2.0, 3.0]]
  assert MIRRORS["base_lin_vel"](ctx)(v).tolist() == [[1.0, -2.0, 3.0]]
  feet = torch.tensor([[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]])  # [left xyz, right xyz]
  assert MIRRORS["foot_contact_forces"](ctx)(feet).tolist() == [[4.0, -5.0, 6.0, 1.0, -2.0, 3.0]]
  assert MIRRORS["foothold_target"](ctx)(feet).tolist() == [[1.0, -2.0, 3.0, 4.0, -5.0, 6.0]]


def test_the_map_flip_moves_a_left_bump_to_the_right(ctx):
  from faststair.planner import PlannerCfg
  from faststair.utils.grid import cell_coords

  h, w = MAP_SHAPE
  grid = torch.zeros(1, h, w)
  grid[0, 30, 20] = 0.15  # ahead and to the left (j > (W-1)/2: y > 0)
  out = MIRRORS["elevation_map"](ctx)(grid.flatten(1)).view(1, h, w)
  (i, j) = [int(k) for k in torch.nonzero(out[0])[0]]
  assert out[0, i, j] == 0.15 and int((out != 0).sum()) == 1
  x0, y0 = cell_coords(PlannerCfg(), torch.tensor(30), torch.tensor(20))
  x1, y1 = cell_coords(PlannerCfg(), torch.tensor(i), torch.tensor(j))
  assert y0 > 0 and float(y1) == pytest.approx(-float(y0)) and float(x1) == float(x0)


def test_the_clock_mirror_is_a_half_period_shift(ctx):
  def clock(phase: torch.Tensor) -> torch.Tensor:  # the foothold command's [sin, cos]
    return torch.stack((torch.sin(2 * math.pi * phase), torch.cos(2 * math.pi * phase)), -1)

  phase = torch.rand(64)
  mirrored = MIRRORS["gait_clock"](ctx)(clock(phase))
  assert torch.allclose(mirrored, clock(torch.remainder(phase + 0.5, 1.0)), atol=1e-5)


def test_the_task_groups_mirror_as_involutions(ctx):
  dims = {"command": 3, "base_ang_vel": 3, "projected_gravity": 3, "gait_clock": 2}
  dims.update(joint_pos=29, joint_vel=29, actions=29, elevation_map=math.prod(MAP_SHAPE))
  dims.update(base_lin_vel=3, base_height=1, foot_contact_forces=6, joint_acc=29)
  dims.update(joint_torques=29, foothold_target=6)
  for terms in (ACTOR_TERMS, ACTOR_TERMS + CRITIC_EXTRA_TERMS):
    mirror = group_mirror(terms, [(dims[t],) for t in terms], ctx)
    x = torch.randn(5, sum(dims[t] for t in terms))
    assert torch.equal(mirror(mirror(x)), x)
    assert not torch.equal(mirror(x), x)


def test_a_term_without_a_mirror_fails_at_build_time_naming_it(ctx):
  with pytest.raises(ValueError, match="'stair_phase'"):
    group_mirror(["command", "stair_phase"], [3, 4], ctx)


def test_a_term_with_history_mirrors_each_frame(ctx):
  mirror = group_mirror(["base_ang_vel", "base_height"], [9, 1], ctx, history=[3, 0])
  x = torch.arange(1.0, 11.0)[None]
  assert mirror(x).tolist() == [[-1.0, 2.0, -3.0, -4.0, 5.0, -6.0, -7.0, 8.0, -9.0, 10.0]]
  with pytest.raises(ValueError, match="'base_ang_vel'.*history_length is 2"):
    group_mirror(["base_ang_vel"], [9], ctx, history=[2])
  with pytest.raises(ValueError, match="'joint_pos'.*not a multiple"):
    group_mirror(["joint_pos"], [30], ctx)


def test_a_signed_perm_checks_its_entries():
  with pytest.raises(ValueError, match="not a permutation"):
    SignedPerm(torch.tensor([0, 0]), torch.ones(2))
  with pytest.raises(ValueError, match="must be"):
    SignedPerm(torch.tensor([1, 0]), torch.tensor([1.0, 0.5]))


def test_the_mirrored_state_gives_the_mirrored_observation():
  """Env 1 is set to env 0's state reflected about the staircase's plane of symmetry y = 0
  (pose, velocities, joints, last action, twist command, gait clock shifted by 1/2, lift-off):
  every term of both groups, read in place, is the mirror of env 0's, the elevation map and
  the planner's targets on the stairs included. Then the rsl_rl function on that env."""
  from mjlab.envs import ManagerBasedRlEnv
  from mjlab.rl import RslRlVecEnvWrapper

  from faststair.rl.symmetry import env_mirrors, g1_symmetry_augmentation
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import NOMINAL_EVENTS, single_staircase, stairs_env_cfg

  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN, play=True)
  cfg.scene.num_envs, cfg.seed = 2, 0
  single_staircase(cfg, rise=0.15, up=False, tread=0.3, platform_width=0.6)
  for name in [n for n in cfg.events if n not in NOMINAL_EVENTS]:
    cfg.events.pop(name)
  cfg.events["reset_base"].params["pose_range"] = {"yaw": (-math.pi, math.pi)}
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  try:
    torch.manual_seed(0)
    env.reset()
    for _ in range(3):
      env.step(0.3 * torch.randn(2, env.action_manager.total_action_dim))
    mirrors = env_mirrors(env)
    jm = mirrors.actions
    assert jm.names == env.scene["robot"].joint_names
    assert float(env.scene.env_origins[0, 1]) == 0.0  # the staircase is symmetric about y = 0

    robot, data, one = env.scene["robot"], env.scene["robot"].data, torch.tensor([1])
    pose, vel = data.root_link_pose_w[:1].clone(), data.root_link_vel_w[:1].clone()
    pose[:, 1] *= -1  # M p
    pose[:, 3:] *= torch.tensor([1.0, -1.0, 1.0, -1.0])  # quaternion of M R M
    vel[:, :3] *= torch.tensor([1.0, -1.0, 1.0])  # M v
    vel[:, 3:] *= torch.tensor([-1.0, 1.0, -1.0])  # -M w (pseudo-vector)
    robot.write_root_state_to_sim(torch.cat((pose, vel), -1), one)
    robot.write_joint_state_to_sim(jm(data.joint_pos[:1]), jm(data.joint_vel[:1]), env_ids=one)
    am = env.action_manager
    a0 = am.action[:1].clone()
    am.process_action(torch.cat((a0, jm(a0))))
    am.apply_action()
    env.scene.write_data_to_sim()
    env.sim.forward()
    env.scene.update(dt=env.physics_dt)
    twist = env.command_manager.get_term("twist")
    twist.vel_command_b[0] = torch.tensor([0.5, 0.2, 0.3])
    twist.vel_command_b[1] = torch.tensor([0.5, -0.2, -0.3])
    fh = env.command_manager.get_term("foothold")
    fh.phase[1] = torch.remainder(fh.phase[0] + 0.5, 1.0)
    fh.swing_left[1] = ~fh.swing_left[0]
    fh.freq[1] = fh.freq[0]
    fh.lift_off_w[1] = fh.lift_off_w[0] * torch.tensor([1.0, -1.0, 1.0])
    fh._planned_at = -1  # plan again, for the state just written
    env.sim.sense()

    om = env.observation_manager
    for group, terms in om.active_terms.items():
      obs = om.compute_group(group)
      mirrored = mirrors.groups[group](obs[:1])
      off = 0
      for term, (dim,) in zip(terms, om.group_obs_term_dim[group], strict=True):
        want, got = mirrored[0, off : off + dim], obs[1, off : off + dim]
        # Contact forces and accelerations go through the contact solver, whose iterations
        # are not exactly mirror-symmetric; the rest is kinematics.
        tol = 1e-4 + 2e-3 * float(want.abs().max())
        assert torch.allclose(got, want, atol=tol), f"{group}/{term}: {(got - want).abs().max()}"
        if term == "elevation_map":  # the map is not left-right symmetric itself
          assert (want - obs[0, off : off + dim]).abs().max() > 0.1
        off += dim

    vec = RslRlVecEnvWrapper(env)
    td = vec.get_observations()
    actions = torch.randn(2, am.total_action_dim)
    obs_aug, act_aug = g1_symmetry_augmentation(env=vec, obs=td, actions=actions)
    assert obs_aug.batch_size == torch.Size([4]) and act_aug.shape == (4, am.total_action_dim)
    for group in td.keys():
      assert torch.equal(obs_aug[group][:2], td[group])
      assert torch.equal(obs_aug[group][2:], mirrors.groups[group](td[group]))
    assert torch.equal(act_aug[2:], jm(actions))
    assert g1_symmetry_augmentation(env=vec, obs=None, actions=actions)[0] is None
    assert g1_symmetry_augmentation(env=vec, obs=td, actions=None)[1] is None
  finally:
    env.close()
