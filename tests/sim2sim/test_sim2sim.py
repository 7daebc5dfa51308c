"""Plain MuJoCo + ONNX Runtime: the ray-cast map agrees with mjlab's sensor, the tower has 33
steps of 17 cm, and a default-pose policy keeps the robot standing."""

import math

import mujoco
import numpy as np
import pytest
import torch

from faststair.robots import robot_spec
from faststair.sim2sim.raycast import MujocoMapScan
from faststair.sim2sim.runner import Sim2Sim, build_model
from faststair.utils.frames import yaw_of_quat


@pytest.fixture
def mjlab_env(one_staircase_cfg):
  from mjlab.envs import ManagerBasedRlEnv

  cfg = one_staircase_cfg(0.15)
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  env.reset()
  for _ in range(3):
    env.step(torch.zeros(2, env.action_manager.total_action_dim))
  yield env
  env.close()


def test_raycast_map_matches_mjlab_sensor_within_a_centimetre(mjlab_env):
  env = mjlab_env
  cmd = env.command_manager.get_term("foothold")
  model = env.sim.mj_model
  data = mujoco.MjData(model)
  data.qpos[:] = env.sim.data.qpos[0].cpu().numpy()
  mujoco.mj_forward(model, data)
  scan = MujocoMapScan(model, robot_spec("g1").planner)
  # Cast from the pose the sensor used (it sensed before the command term read the robot).
  sensor = cmd.sensor.data
  yaw = float(yaw_of_quat(sensor.quat_w[0].double().cpu().numpy()))
  ours = scan.world_heights(data, sensor.pos_w[0].cpu().numpy(), yaw)
  theirs = cmd.heights_w[0].cpu().numpy()
  both = np.isfinite(ours) & np.isfinite(theirs)
  assert both.mean() > 0.95
  assert len(np.unique(np.round(theirs[both], 2))) >= 3  # the map really spans several steps
  # Within a centimetre everywhere, except rays that pass within ~1 mm of a riser: there MuJoCo
  # Warp's ray-box test (float32) can land on the neighbouring step. Such a cell must then
  # match a plain-MuJoCo ray moved by 2 mm, and be rare.
  bad = np.argwhere(both & (np.abs(ours - theirs) > 0.01))
  assert len(bad) <= 0.01 * both.sum()
  group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
  geom = np.zeros(1, dtype=np.int32)
  hits = sensor.hit_pos_w[0].cpu().numpy().reshape(25, 37, 3).transpose(1, 0, 2)
  top = float(sensor.pos_w[0, 2]) + 1.0
  for i, j in bad:
    nudged = []
    for dx, dy in ((0.002, 0), (-0.002, 0), (0, 0.002), (0, -0.002)):
      p = np.array([hits[i, j, 0] + dx, hits[i, j, 1] + dy, top])
      nudged.append(top - mujoco.mj_ray(model, data, p, np.array([0, 0, -1.0]), group, 1, -1, geom))
    assert np.min(np.abs(np.array(nudged) - theirs[i, j])) < 0.01, (i, j)


def test_tower_has_33_steps_of_17_cm():
  model, layout = build_model(robot_spec("g1"), "tower")
  names = [model.geom(i).name for i in range(model.ngeom)]
  assert sum(n.startswith("terrain_step_") for n in names) == 33
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
  geom = np.zeros(1, dtype=np.int32)
  tops = []
  for n in range(33):
    a = layout.riser_angle(n) + 0.5 * layout.step_angle  # mid-tread of step n
    z = (n + 1) * 0.17 + 0.5  # from just above the step
    p = np.array([layout.walk_radius * math.cos(a), layout.walk_radius * math.sin(a), z])
    tops.append(z - mujoco.mj_ray(model, data, p, np.array([0, 0, -1.0]), group, 1, -1, geom))
  np.testing.assert_allclose(tops, 0.17 * np.arange(1, 34), atol=1e-6)
  assert layout.top_height == pytest.approx(33 * 0.17)


def test_default_pose_policy_keeps_the_robot_standing(zero_policy, default_pose_rollout):
  _, policy = zero_policy
  sim = Sim2Sim(policy, "stairs15")
  start_z = sim.data.qpos[2]
  plain = []
  for _ in range(int(1.0 / sim.control_dt)):
    sim.step(np.zeros(3))
    plain.append(sim.data.qpos[[0, 2]].copy())
  assert not sim.fallen()
  assert sim.data.qpos[2] > start_z - 0.1
  # Sim-to-sim: the same default-pose hold in mjlab (MuJoCo Warp) on flat ground follows the
  # same base trajectory (the G1's knees-bent pose slowly tips forward in both).
  warp = default_pose_rollout(robot_spec("g1"), len(plain))
  np.testing.assert_allclose(np.array(plain)[:30], warp[:30], atol=0.02)


def test_policy_through_the_simulated_camera(zero_policy, tmp_path):
  from faststair.sim2sim.command import Sim2SimArgs

  _, policy = zero_policy
  res = Sim2SimArgs(policy=policy, duration=0.5, perception="camera", out=tmp_path).run()
  # The policy saw the camera's fused map, not the ray-cast truth: close to it where seen, but
  # neither exact (depth noise) nor complete (the camera sees ahead, not behind the robot).
  quality = res.map_quality
  assert 0 < quality.rmse_m < 0.05 and 0.3 < quality.coverage < 1.0
  assert quality.perception_ms_mean > 0


def test_stairs_layout_heights():
  _, layout = build_model(robot_spec("g1"), "stairs15")
  # 10 steps of 15 cm x 30 cm from x = 2, a 2 m landing at 1.5 m, the same flight down.
  assert layout.height_at(1.99) == 0.0 and layout.height_at(2.01) == pytest.approx(0.15)
  assert layout.height_at(5.5) == pytest.approx(1.5)
  assert layout.height_at(layout.end_x - 0.01) == pytest.approx(0.15)
  assert layout.height_at(layout.end_x + 0.01) == 0.0
