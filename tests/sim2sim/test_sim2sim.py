"""Sim-to-sim as the CPU engine's one-env case: the scenes are mjlab sub-terrains the engine's
ray caster sees exactly, the run is the task's own env (its command, clock, observation and
fall test), and a default-pose policy keeps the robot standing as on MuJoCo Warp."""

import json
import math

import mujoco
import numpy as np
import pytest
import torch

from faststair.robots import robot_spec
from faststair.sim2sim.raycast import MujocoMapScan, scene_model
from faststair.sim2sim.runner import Sim2Sim, stairs_profile
from faststair.terrain.scenes import scene_layout

DOWN = np.array([0.0, 0.0, -1.0])
GROUP0 = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)


def _mj_ray_height(model, data, x: float, y: float, z0: float) -> float:
  geom = np.zeros(1, dtype=np.int32)
  dist = mujoco.mj_ray(model, data, np.array([x, y, z0]), DOWN, GROUP0, 1, -1, geom)
  return z0 - dist if dist >= 0 else math.nan


@pytest.mark.parametrize("scene", ["stairs15", "tower"])
def test_map_scan_sees_the_scene_as_mj_ray_does(scene):
  """The engine's caster (turned boxes and the tower's cylinder included) against MuJoCo's own
  ray-geom tests, over the whole scene and at map-scan poses on it."""
  model, layout = scene_model(robot_spec("g1"), scene)
  data = mujoco.MjData(model)
  mujoco.mj_kinematics(model, data)
  scan = MujocoMapScan(model, robot_spec("g1").planner)
  rng = np.random.default_rng(0)
  z0 = 8.0
  if scene == "tower":
    r = rng.uniform(0.0, layout.outer_radius + 0.5, 3000)
    a = rng.uniform(0.0, 2 * math.pi, 3000)
    xy = np.stack([r * np.cos(a), r * np.sin(a)], -1)
  else:
    xy = np.stack([rng.uniform(-1.0, layout.end_x + 1.0, 3000), rng.uniform(-2, 2, 3000)], -1)
  pnt = torch.from_numpy(np.concatenate([xy, np.full((len(xy), 1), z0)], -1))
  dist = scan.caster.cast_down(pnt, 10.0)[0].numpy()
  ours = z0 - dist
  theirs = np.array([_mj_ray_height(model, data, x, y, z0) for x, y in xy])
  # The caster casts in float32, as MuJoCo Warp's rays do: within a few float32 ulps of
  # MuJoCo C's float64 ones (one ulp at 8 m is 9.5e-7 m).
  np.testing.assert_allclose(ours, theirs, atol=4e-6)
  levels = np.unique(np.round(theirs / layout.rise))
  assert len(levels) == layout.steps + 1 + (scene == "tower")  # the ground, every step (column)
  # The map scan from a pose on the tower's tenth step: the planner's 37 x 25 grid as mj_ray
  # sees it from 1 m above the base, several steps in view.
  if scene == "tower":
    from faststair.utils.frames import yaw_to_world_xy

    a = layout.riser_angle(10) + 0.5 * layout.step_angle
    base = np.array([layout.walk_radius * math.cos(a), layout.walk_radius * math.sin(a), 2.6])
    yaw = a + math.pi / 2
    heights = scan.world_heights(base, yaw)
    assert heights.shape == (37, 25)
    assert len(np.unique(np.round(heights / layout.rise))) >= 5
    ray_xy = base[:2] + yaw_to_world_xy(scan.grid, yaw)
    expected = [_mj_ray_height(model, data, x, y, base[2] + 1.0) for x, y in ray_xy.reshape(-1, 2)]
    np.testing.assert_allclose(heights.ravel(), expected, atol=4e-6)


def test_tower_has_33_steps_of_17_cm():
  model, layout = scene_model(robot_spec("g1"), "tower")
  names = [model.geom(i).name for i in range(model.ngeom)]
  assert sum(n.startswith("terrain_step_") for n in names) == 33
  data = mujoco.MjData(model)
  mujoco.mj_kinematics(model, data)
  tops = []
  for n in range(33):
    a = layout.riser_angle(n) + 0.5 * layout.step_angle  # mid-tread of step n
    r = layout.walk_radius
    tops.append(_mj_ray_height(model, data, r * math.cos(a), r * math.sin(a), (n + 1) * 0.17 + 0.5))
  np.testing.assert_allclose(tops, 0.17 * np.arange(1, 34), atol=1e-6)
  assert layout.top_height == pytest.approx(33 * 0.17)


def test_stairs_layout_heights():
  layout = scene_layout("stairs15")
  # 10 steps of 15 cm x 30 cm from x = 2, a 2 m landing at 1.5 m, the same flight down.
  assert layout.height_at(1.99) == 0.0 and layout.height_at(2.01) == pytest.approx(0.15)
  assert layout.height_at(5.5) == pytest.approx(1.5)
  assert layout.height_at(layout.end_x - 0.01) == pytest.approx(0.15)
  assert layout.height_at(layout.end_x + 0.01) == 0.0
  model, _ = scene_model(robot_spec("g1"), "stairs15")
  data = mujoco.MjData(model)
  mujoco.mj_kinematics(model, data)
  # Off the risers (a ray exactly on the edge two boxes share slips between them in mj_ray).
  for x in np.linspace(-0.5, layout.end_x + 0.5, 41) + 0.0137:
    assert _mj_ray_height(model, data, x, 0.3, 3.0) == pytest.approx(layout.height_at(x), abs=1e-9)


def _ramp(sim) -> np.ndarray:
  """A command of the run's time: forward and turning, ramping from 0."""
  return np.array([0.5 * sim.time, 0.0, -0.2 * sim.time])


@pytest.fixture(scope="module")
def stairs_run(zero_policy):
  """A default-pose policy on stairs15 under a command ramp (it stands ~1.4 s)."""
  _, policy = zero_policy
  sim = Sim2Sim(policy, "stairs15", gait_freq=1.2, command=_ramp)
  yield sim
  sim.close()


def test_the_run_is_the_tasks_env_on_the_cpu_engine(stairs_run):
  from faststair.engines import engine_of

  sim = stairs_run
  from faststair.tasks.stairs_env_cfg import NOMINAL_EVENTS

  assert engine_of(sim.env) == "mujoco" and sim.env.num_envs == 1
  # The robot stands at the scene's start, facing +x, at its default pose, nominal: of the
  # training's events only the resets of the base and the joints are left (every mode).
  events = {n for names in sim.env.event_manager.active_terms.values() for n in names}
  assert events == set(NOMINAL_EVENTS)
  np.testing.assert_allclose(sim.base_pos()[:2], 0.0, atol=1e-6)
  assert sim.base_yaw() == pytest.approx(0.0, abs=1e-6)
  # The task's actor observation, the layout the policy was exported with; no critic, no
  # rewards (only training reads them).
  assert sim.observation().shape == (1, sum(d for _, d in sim.meta.observation_layout))
  assert "critic" not in sim.env.observation_manager.active_terms
  assert not sim.env.reward_manager.active_terms


def test_the_scripted_command_and_the_clock_run_in_the_tasks_order(stairs_run):
  sim = stairs_run
  sim.reset()
  dt = sim.control_dt
  phases = [sim.phase]
  for k in range(50):
    command = sim.commanded()
    # The command the policy acts on in step k is the profile at the step's start, k dt ...
    np.testing.assert_allclose(command, [0.5 * k * dt, 0.0, -0.2 * k * dt], atol=1e-6)
    # ... and it is the observation's command term (the first three values, unscaled).
    np.testing.assert_allclose(sim.observation()[0, :3], command, atol=1e-6)
    sim.step()
    assert not sim.fallen()
    phases.append(sim.phase)
  # The task's gait clock, at the run's frequency (training draws it per episode).
  np.testing.assert_allclose(np.diff(phases) % 1.0, 1.2 * dt, atol=1e-5)
  assert sim.time == pytest.approx(50 * dt)


def test_stairs_profile_by_hand():
  # 0 for 2 s, a ramp to v_max over 8 s, 3 s at v_max, down over 8 s, then 0.
  got = [stairs_profile(t, 1.6) for t in (1.0, 2.0, 6.0, 10.0, 12.0, 17.0, 21.0, 30.0)]
  np.testing.assert_allclose(got, [0.0, 0.0, 0.8, 1.6, 1.6, 0.8, 0.0, 0.0])


def test_a_fall_is_the_tasks_termination(stairs_run):
  """Tipping the base past the task's 70 deg ends the run in that step: `fallen()` is the
  task's termination, the terminal state stays (no auto-reset), and stepping on is refused."""
  sim = stairs_run
  sim.reset()
  robot = sim.env.scene["robot"]
  pose = robot.data.root_link_pose_w.clone()
  tilt = math.radians(80.0)
  pose[0, 3:7] = torch.tensor([math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0])
  robot.write_root_link_pose_to_sim(pose)
  sim.step()
  assert sim.fallen()
  assert sim.env.termination_manager.get_term("fell_over")[0]
  assert sim.env.scene["robot"].data.projected_gravity_b[0, 2] > -math.cos(math.radians(70))
  with pytest.raises(RuntimeError, match="episode ended in the last step"):
    sim.step()
  sim.reset()
  assert not sim.fallen() and sim.time == 0.0
  assert sim.env.scene["robot"].data.projected_gravity_b[0, 2] == pytest.approx(-1.0, abs=1e-4)
  sim.step()  # the explicit reset cleared mjlab's pending reset: the run steps on
  assert not sim.fallen() and sim.time == pytest.approx(sim.control_dt)


def test_first_difference_by_hand():
  from faststair.sim2sim.runner import _first_difference

  inf = math.inf
  assert _first_difference([[-inf, inf], [0.0, 1.0]], [[-inf, inf], [0.0, 1.0 + 1e-9]]) is None
  assert _first_difference(0.5, [0.5, 0.5, 0.5]) is None  # one number for a uniform list
  assert _first_difference([1.0, [2.0, 3.0]], [1.0, [2.0, 3.1]]) == ("[1][1]", 3.0, 3.1)
  assert _first_difference(["a", "b"], ["a", "c"]) == ("[1]", "b", "c")
  assert _first_difference([1, 2], [1, 2, 3]) == ("", "2 values", "3")
  assert _first_difference([True], [False]) == ("[0]", True, False)


def test_a_run_stops_at_the_fall_and_reports_it(zero_policy, tmp_path):
  """The default-pose hold tips over after ~1.4 s: the run ends in that step, the result
  and the trajectory end at the terminal state, and the engine is recorded."""
  import csv

  from faststair.sim2sim.command import Sim2SimArgs

  _, policy = zero_policy
  res = Sim2SimArgs(policy=policy, duration=3.0, out=tmp_path).run()
  assert res.fell and 0.8 < res.fell_at_s < 2.5 and res.engine == "mujoco"
  assert res.simulated_s == pytest.approx(res.fell_at_s)
  rows = list(csv.DictReader(open(tmp_path / "stairs15.csv")))
  assert float(rows[-1]["t_s"]) == pytest.approx(res.fell_at_s)
  assert float(rows[-1]["z_m"]) < float(rows[0]["z_m"]) - 0.1  # the base went down
  assert res.outcome.final_x_m == pytest.approx(float(rows[-1]["x_m"]))
  assert (tmp_path / "stairs15.png").stat().st_size > 0


@pytest.mark.parametrize(
  ("entry", "value", "named"),
  [
    ("joint_stiffness", "scaled", r"joint_stiffness\[0\] = "),
    ("action_scale", 0.3, r"action_scale\[0\] = 0.3"),
    ("observation_terms_scale", "first", r"observation_terms_scale\[0\]"),
  ],
)
def test_an_export_of_another_task_version_is_refused(
  zero_policy, tmp_path, with_metadata, entry, value, named
):
  """What the task applies around the policy (gains, action scale, observation scales) must
  be what the policy was exported with, or the run would silently differ from training."""
  import onnx

  from faststair.utils.errors import FastStairInputError

  _, policy = zero_policy
  props = {p.key: p.value for p in onnx.load(str(policy)).metadata_props}
  old = json.loads(props[entry])
  if value == "scaled":
    value = [2 * x for x in old]
  elif value == "first":
    value = [[2 * v for v in old[0]] if isinstance(old[0], list) else 2 * old[0], *old[1:]]
  changed = with_metadata(policy, tmp_path / "other.onnx", **{entry: value})
  with pytest.raises(FastStairInputError, match=named):
    Sim2Sim(changed, "stairs15")


def test_default_pose_policy_keeps_the_robot_standing(zero_policy, default_pose_rollout):
  _, policy = zero_policy
  sim = Sim2Sim(policy, "stairs15")
  try:
    start_z = sim.base_pos()[2]
    plain = []
    for _ in range(int(1.0 / sim.control_dt)):
      sim.step()
      plain.append(sim.base_pos()[[0, 2]].copy())
    assert not sim.fallen()
    assert sim.base_pos()[2] > start_z - 0.1
  finally:
    sim.close()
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
