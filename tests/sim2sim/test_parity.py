"""Sim-to-sim parity: for the same state (qpos, qvel, previous action, clock phase, command,
terrain), the actor observation sim2sim builds in plain MuJoCo equals the one mjlab builds in
training, term by term, for the G1 and for Oli; and one sim2sim control step is one of mjlab's
(same rate, decimation and clock).

mjlab's play task (noise off) runs one robot on a single seeded staircase with small random
actions plus a knee bend on the clock's swing leg, so the joints move, the feet stand at
different heights and the clock is mid-swing (a snapshot in each half of the gait cycle). Its
state is copied into a `Sim2Sim` built on mjlab's own compiled model, so the terrain is the
same geoms. The ray length is cut so the rays reach the platform and the first step down but
not the flights below: the map then holds two levels and unknown cells, whose fill (the clock's
stance sole) is compared too."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from faststair.robots import robot_spec

RISE = 0.15
PROPRIO_ATOL = 1e-4
MAP_ATOL = 0.01
SNAPSHOT_PHASES = ((0.2, 0.3), (0.7, 0.8))
"""Clock windows of the two snapshots: mid left swing, mid right swing."""


def _staircase_env(robot, make_cfg, strip, seed: int = 3):
  """`robot`'s play task on one pyramid staircase (spawned on its top platform, random
  heading), without the randomisations plain MuJoCo would not reproduce, and with a fixed,
  non-zero twist command whose three components differ (an order or sign slip shows)."""
  from mjlab.envs import ManagerBasedRlEnv

  cfg = strip(make_cfg(RISE, num_envs=1, seed=seed, robot=robot))
  cfg.events["reset_base"].params["pose_range"] = {"yaw": (-math.pi, math.pi)}
  twist = cfg.commands["twist"]
  twist.heading_command = False
  twist.ranges.heading = None
  twist.rel_standing_envs = twist.rel_world_envs = twist.rel_forward_envs = 0.0
  twist.init_velocity_prob = 0.0
  twist.ranges.lin_vel_x, twist.ranges.lin_vel_y, twist.ranges.ang_vel_z = (
    (0.5, 0.5),
    (0.2, 0.2),
    (-0.3, -0.3),
  )
  return ManagerBasedRlEnv(cfg=cfg, device="cpu")


def _swing_bend(env, swing_left: bool) -> torch.Tensor:
  """Actions that bend the swing leg's knee (+0.6 rad) and hip (-0.3 rad): the foot lifts."""
  term = env.action_manager.get_term("joint_pos")
  scale = torch.as_tensor(term.scale).reshape(-1).expand(term.action_dim)
  side = "left" if swing_left else "right"
  out = torch.zeros(1, term.action_dim)
  for j, name in enumerate(term.target_names):
    if name == f"{side}_knee_joint":
      out[0, j] = 0.6 / scale[j]
    elif name == f"{side}_hip_pitch_joint":
      out[0, j] = -0.3 / scale[j]
  assert out.abs().sum() > 0, term.target_names
  return out


def _snapshot(env, obs) -> dict:
  """Everything sim2sim needs to rebuild env 0's state, and mjlab's observation of it (copies:
  mjlab updates its buffers in place)."""
  foothold = env.command_manager.get_term("foothold")

  def copy(t: torch.Tensor) -> np.ndarray:
    return t.detach().cpu().numpy().copy()

  return {
    "qpos": copy(env.sim.data.qpos[0]).astype(np.float64),
    "qvel": copy(env.sim.data.qvel[0]).astype(np.float64),
    "last_action": copy(env.action_manager.action[0]),
    "phase": float(foothold.phase[0]),
    "freq": float(foothold.freq[0]),
    "swing_left": bool(foothold.swing_left[0]),
    "command": copy(env.command_manager.get_command("twist")[0]).astype(np.float64),
    "obs": copy(obs["actor"][0]),
    "heights_w": copy(foothold.heights_w[0]),
    "feet_z": copy(foothold.feet_w()[0, :, 2]),
    "stance_z": float(foothold.stance_sole_z()[0]),
    "base_z": float(env.scene["robot"].data.root_link_pos_w[0, 2]),
  }


@pytest.fixture(scope="module", params=["g1", "oli"])
def case(request):
  """(robot, policy, env, [two snapshots], ray length). The env is left at the second one."""
  from faststair.tasks.stairs_env_cfg import MAP_SCAN

  if request.param == "oli":
    robot = robot_spec("oli", request.getfixturevalue("oli_description"))
    _, policy = request.getfixturevalue("oli_zero_policy")
  else:
    robot = robot_spec("g1")
    _, policy = request.getfixturevalue("zero_policy")
  env = _staircase_env(
    robot,
    request.getfixturevalue("one_staircase_cfg"),
    request.getfixturevalue("without_randomisation"),
  )
  # Rays start 1 m above the base, ~base_height above the stance sole: this length reaches
  # the platform and the first step down, not the second.
  max_distance = 1.0 + robot.base_height + 1.5 * RISE
  env.scene[MAP_SCAN].cfg.max_distance = max_distance
  obs, _ = env.reset()
  foothold = env.command_manager.get_term("foothold")
  gen = torch.Generator().manual_seed(0)
  snaps = []
  for _ in range(int(3.0 / env.step_dt)):
    noise = 0.5 * (2 * torch.rand(1, env.action_manager.total_action_dim, generator=gen) - 1)
    obs, *_ = env.step(noise + _swing_bend(env, bool(foothold.swing_left[0])))
    lo, hi = SNAPSHOT_PHASES[len(snaps)]
    if lo < float(foothold.phase[0]) < hi and env.episode_length_buf[0] > 5:
      snaps.append(_snapshot(env, obs))
      if len(snaps) == len(SNAPSHOT_PHASES):
        break
  assert len(snaps) == 2, "the clock never reached both snapshot windows"
  yield robot, policy, env, snaps, max_distance
  env.close()


def _sim2sim(case, perception: str = "ground-truth"):
  from faststair.sim2sim.runner import Sim2Sim

  robot, policy, env, _, max_distance = case
  sim = Sim2Sim(policy, env.sim.mj_model, perception=perception)
  assert sim.robot.name == robot.name
  sim.map_scan.max_distance = max_distance
  return sim


def _load(sim, snap: dict) -> None:
  sim.gait_freq = snap["freq"]
  sim.set_state(snap["qpos"], snap["qvel"], last_action=snap["last_action"], phase=snap["phase"])


def _split(sim, flat: np.ndarray) -> dict[str, np.ndarray]:
  """A flat actor observation cut into its terms by the policy metadata's layout."""
  out, i = {}, 0
  for name, dim in sim.meta.observation_layout:
    out[name] = flat[i : i + dim]
    i += dim
  assert i == len(flat)
  return out


@pytest.mark.parametrize("which", [0, 1], ids=["left-swing", "right-swing"])
def test_actor_observation_matches_mjlab_term_by_term(case, which):
  _, _, _, snaps, _ = case
  snap = snaps[which]
  sim = _sim2sim(case)
  _load(sim, snap)
  ours = sim.observation_terms(snap["command"])
  theirs = _split(sim, snap["obs"])
  assert list(ours) == list(theirs)
  # The state is no trivial one: the joints move, the feet are apart in height (a stance
  # sole taken from the wrong foot would show in the map fill, 50x its tolerance), the clock
  # is mid-swing.
  assert np.abs(theirs["joint_vel"]).max() > 0.1
  assert abs(snap["feet_z"][0] - snap["feet_z"][1]) > 50 * PROPRIO_ATOL
  assert sim.swing_left == snap["swing_left"] == (which == 0)
  for name in ours:
    if name == "elevation_map":
      continue
    np.testing.assert_allclose(ours[name], theirs[name], rtol=0, atol=PROPRIO_ATOL, err_msg=name)
  # The map: two terrain levels and unknown cells, the same cells unknown in both.
  heights = snap["heights_w"].ravel()
  known = np.isfinite(heights)
  assert 0.1 < known.mean() < 0.9
  assert len(np.unique(np.round(heights[known] / RISE))) >= 2
  ours_map, theirs_map = ours["elevation_map"], theirs["elevation_map"]
  np.testing.assert_array_equal(np.isfinite(sim.world_map()).ravel(), known)
  np.testing.assert_allclose(ours_map, theirs_map, rtol=0, atol=MAP_ATOL)
  # Unknown cells read the clock's stance sole, relative to the base, in both; that value
  # is kinematics only, so it holds to the proprioceptive tolerance.
  fill = snap["stance_z"] - snap["base_z"]
  np.testing.assert_allclose(theirs_map[~known], fill, atol=PROPRIO_ATOL)
  np.testing.assert_allclose(ours_map[~known], fill, atol=PROPRIO_ATOL)


def test_camera_map_fills_unseen_cells_at_the_stance_sole(case):
  _, _, _, snaps, _ = case
  snap = snaps[0]
  sim = _sim2sim(case, perception="camera")
  _load(sim, snap)
  seen = []
  world_map = sim.world_map
  sim.world_map = lambda: seen.append(world_map()) or seen[-1]
  obs_map = sim.observation_terms(snap["command"])["elevation_map"]
  unseen = ~np.isfinite(seen[-1]).ravel()
  # One frame from the head camera sees the terrain ahead, not the cells behind or under it.
  assert 0.1 < unseen.mean() < 0.95
  np.testing.assert_allclose(obs_map[unseen], snap["stance_z"] - snap["base_z"], atol=1e-4)
  # The seen cells are terrain, within the D435i's noise of the true map, not the fill.
  truth = np.nan_to_num(snap["heights_w"].ravel() - snap["base_z"], nan=np.inf)
  assert np.median(np.abs(obs_map[~unseen] - truth[~unseen])) < 0.02


def test_a_control_step_is_mjlabs(case):
  """Decimation, physics step and clock: one sim2sim step from the copied state lands where
  mjlab's step does. MuJoCo and MuJoCo Warp agree to ~1e-6 on the G1's capsule soles; Oli's box
  soles on a box step get 2 contacts in MuJoCo and 1 in MuJoCo Warp (same state), which moves
  its ankles by up to ~2e-3 rad in one 10 ms step, so its physics is held to 1e-2 (a wrong
  decimation doubles or halves the step: far more)."""
  robot, _, env, snaps, _ = case
  snap = snaps[-1]
  sim = _sim2sim(case)
  assert sim.control_dt == pytest.approx(env.step_dt) == pytest.approx(robot.control_dt)
  assert sim.decimation == env.cfg.decimation
  _load(sim, snap)
  t0 = sim.data.time
  obs, *_ = env.step(torch.zeros(1, env.action_manager.total_action_dim))
  sim.step(snap["command"])  # the zero policy: the same zero action
  assert sim.data.time - t0 == pytest.approx(env.step_dt, abs=1e-9)
  foothold = env.command_manager.get_term("foothold")
  assert sim.phase == pytest.approx(float(foothold.phase[0]), abs=1e-6)
  qpos = env.sim.data.qpos[0].cpu().numpy()
  atol = 1e-4 if robot.name == "g1" else 1e-2
  np.testing.assert_allclose(sim.data.qpos, qpos, atol=atol)
  # The observation after the step is built from the state after it (sensors and sites
  # refreshed, not one physics step old): the G1's matches mjlab's at the physics tolerance.
  ours, theirs = sim.observation_terms(snap["command"]), _split(sim, obs["actor"][0].numpy())
  np.testing.assert_array_equal(ours["actions"], 0.0)
  np.testing.assert_allclose(ours["gait_clock"], theirs["gait_clock"], atol=PROPRIO_ATOL)
  if robot.name == "g1":
    for name in ("base_ang_vel", "projected_gravity", "joint_pos", "joint_vel"):
      np.testing.assert_allclose(ours[name], theirs[name], atol=1e-3, err_msg=name)
