"""The foothold command's debug visuals on the real stair env (play config, CPU, 2 envs).

Each drawing is held against the command's state read independently of the drawing code (its
public properties, the robot's data, the map-scan sensor's hits), through a visualiser that
records every call; the target history against the targets recorded step by step; and its
re-initialisation on both of mjlab's reset paths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from faststair.planner import height_at
from faststair.planner.dcm import nominal_step
from faststair.robots import robot_spec
from faststair.tasks.mdp import foothold_command as fc
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.stairs_env_cfg import stairs_env_cfg
from faststair.utils.frames import world_to_yaw_xy, yaw_to_world_xy

NUM_ENVS = 2
GAIT_HZ = 2.5
"""Stepping frequency of the test env: a swing every 1 / (2 f) = 0.2 s, 10 control steps, so
that five swings end before the default pose (zero actions) topples, after ~1.2 s."""
RUN_IN_STEPS = 50
"""Five swings: three targets in the left foot's history, two in the right one's."""
ATOL = 1e-5


@pytest.fixture(scope="module")
def env():
  """The play config, the robots at the centre of the flat 1.2 m pit of one 15 cm inverted
  pyramid (their 1.8 m maps see the flights rising around it; any heading), the gait at a
  fixed `GAIT_HZ`."""
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.tasks.stairs_env_cfg import single_staircase

  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN, play=True)
  cfg.scene.num_envs = NUM_ENVS
  cfg.seed = cfg.scene.terrain.terrain_generator.seed = 0
  single_staircase(cfg, rise=0.15, up=True, platform_width=1.2)
  pose = cfg.events["reset_base"].params["pose_range"]
  pose["x"] = pose["y"] = (0.0, 0.0)
  cfg.commands["foothold"].gait_freq_range = (GAIT_HZ, GAIT_HZ)
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  env.reset()
  yield env
  env.close()


def _command(env):
  return env.command_manager.get_term("foothold")


def _run_in(env, steps: int, reset: bool = True) -> list[tuple[torch.Tensor, ...]]:
  """From a full reset (unless not `reset`), `steps` steps of the default pose (zero actions);
  returns (swing_left, target_w, episode_length_buf) before the first step and after each."""
  if reset:
    env.reset()
  cmd = _command(env)
  actions = torch.zeros(env.num_envs, env.action_manager.total_action_dim)

  def record():
    return cmd.swing_left.clone(), cmd.target_w.clone(), env.episode_length_buf.clone()

  records = [record()]
  for _ in range(steps):
    env.step(actions)
    records.append(record())
  return records


def _expected_history(records, env_id: int) -> list[list[np.ndarray]]:
  """Per foot (left, right), newest first: the last target of each of its swings finished in
  this episode (a hand-over of the swing between two records; a reset starts afresh)."""
  out: list[list[np.ndarray]] = [[], []]
  for (left_before, target_before, _), (left_now, _, length) in zip(
    records, records[1:], strict=False
  ):
    if int(length[env_id]) == 0:  # auto-reset in this step
      out = [[], []]
    elif bool(left_before[env_id]) != bool(left_now[env_id]):
      foot = 0 if bool(left_before[env_id]) else 1
      out[foot].insert(0, target_before[env_id].numpy().astype(np.float64))
  return [h[: fc.HISTORY_LEN] for h in out]


def _state(env) -> dict[str, torch.Tensor]:
  """What the visuals should show, from the command's properties, the robot and the sensor."""
  cmd, robot = _command(env), env.scene["robot"]
  planner = cmd.cfg.planner
  data = robot.data
  base, yaw = data.root_link_pos_w, data.heading_w
  stance = cmd.stance_foot_w()
  com, com_vel = fc.whole_body_com_w(robot)
  xi = com[:, :2] + com_vel[:, :2] / math.sqrt(planner.gravity / planner.z0)
  v_cmd = env.command_manager.get_command("twist")[:, :2]
  step = nominal_step(v_cmd, cmd.swing_time, planner.step_width, cmd.swing_left)
  nominal = stance[:, :2] + yaw_to_world_xy(step, yaw)
  # The planner's window: its candidate cells around the cell nearest the nominal target
  # (`plan_footholds`), the outermost candidates' centres at +- half cells.
  nominal_yaw = world_to_yaw_xy(nominal - base[:, :2], yaw)
  res = planner.resolution
  h, w = planner.map_shape
  ci = torch.round(nominal_yaw[:, 0] / res + (h - 1) / 2)
  cj = torch.round(nominal_yaw[:, 1] / res + (w - 1) / 2)
  centre_yaw = torch.stack(((ci - (h - 1) / 2) * res, (cj - (w - 1) / 2) * res), -1)
  hx, hy = (n * res for n in planner.window_half_cells)
  assert (hx, hy) == pytest.approx((0.3, 0.3))  # the paper's 0.6 m x 0.6 m
  half = torch.tensor([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]])
  corners_xy = base[:, None, :2] + yaw_to_world_xy(centre_yaw[:, None] + half, yaw[:, None])
  z_nom = height_at(planner, cmd.heights_w, world_to_yaw_xy(nominal - base[:, :2], yaw))
  z_nom = torch.where(torch.isfinite(z_nom), z_nom, stance[:, 2])
  sensor = env.scene["map_scan"].data
  hits = sensor.hit_pos_w.view(-1, w, h, 3).transpose(1, 2)
  hit = (sensor.distances >= 0).view(-1, w, h).transpose(1, 2)
  return dict(
    target=cmd.target_w,
    desired=cmd.desired_w,
    lift_off=cmd.lift_off_w,
    swing_left=cmd.swing_left,
    history=cmd.target_history_w,
    stance=stance,
    xi=xi,
    corners=torch.cat((corners_xy, z_nom[:, None, None].expand(-1, 4, 1)), -1),
    hits=hits,
    hit=hit,
  )


@pytest.fixture(scope="module")
def played(env, recording_visualizer):
  """After `RUN_IN_STEPS` steps: (the visualiser's calls for both envs, `_state`, records)."""
  records = _run_in(env, RUN_IN_STEPS)
  vis = recording_visualizer(show_all_envs=True)
  env.command_manager.debug_vis(vis)
  state = {k: v.clone().double().numpy() for k, v in _state(env).items()}
  return vis, state, records


def _close(a, b, atol=ATOL) -> bool:
  return bool(np.allclose(np.asarray(a, dtype=np.float64), np.asarray(b), atol=atol, rtol=0))


def test_training_config_has_no_debug_vis_and_play_has():
  robot = robot_spec("g1")
  assert stairs_env_cfg(robot, PRETRAIN, play=False).commands["foothold"].debug_vis is False
  assert stairs_env_cfg(robot, PRETRAIN, play=True).commands["foothold"].debug_vis is True


def test_target_sphere_at_the_swing_target(played):
  vis, s, _ = played
  for b in range(NUM_ENVS):
    kind, a = vis.find(f"foothold/{b}/target")
    assert kind == "sphere" and _close(a["center"], s["target"][b])
    foot = 0 if s["swing_left"][b] else 1
    assert tuple(a["color"][:3]) == fc.FOOT_RGB[foot] and a["radius"] == fc.TARGET_RADIUS


def test_history_spheres_are_each_foots_last_targets_newest_first(played):
  vis, s, records = played
  for b in range(NUM_ENVS):
    expected = _expected_history(records, b)
    assert len(expected[0]) >= 2 and len(expected[1]) >= 2, "run in longer: too few swings"
    drawn = vis.labelled(f"foothold/{b}/history/")
    assert len(drawn) == len(expected[0]) + len(expected[1])
    for foot, side in enumerate(("left", "right")):
      for age, target in enumerate(expected[foot]):
        kind, a = drawn[f"foothold/{b}/history/{side}/{age}"]
        assert kind == "sphere" and _close(a["center"], target), (b, side, age)
        # Faded towards white with age, opaque (the viser viewer has one opacity per batch).
        fade = fc.HISTORY_FADE[age]
        want = (*(c + fade * (1 - c) for c in fc.FOOT_RGB[foot]), 1.0)
        assert a["color"] == pytest.approx(want)
        assert _close(s["history"][b, foot, age], target)
    whiteness = {sum(a["color"][:3]) for _, a in drawn.values()}
    assert len(whiteness) > 1  # they fade with age


def test_swing_reference_runs_from_lift_off_to_the_target(played):
  vis, s, _ = played
  for b in range(NUM_ENVS):
    segs = vis.labelled(f"foothold/{b}/swing_ref/")
    assert len(segs) == fc.SWING_REF_SAMPLES - 1
    pts = [segs[f"foothold/{b}/swing_ref/{i}"][1] for i in range(len(segs))]
    assert all(kind == "cylinder" for kind, _ in segs.values())
    assert _close(pts[0]["start"], s["lift_off"][b]) and _close(pts[-1]["end"], s["target"][b])
    for p, q in zip(pts, pts[1:], strict=False):
      assert _close(p["end"], q["start"])  # one connected curve
    # It rises over both ends (the apex clears the higher by the clearance).
    top = max(p["end"][2] for p in pts)
    clearance = robot_spec("g1").swing_clearance
    assert top > max(s["lift_off"][b, 2], s["target"][b, 2]) + 0.5 * clearance
    kind, a = vis.find(f"foothold/{b}/desired")
    assert _close(a["center"], s["desired"][b])


def test_window_outline_around_the_nominal_target(played):
  vis, s, _ = played
  for b in range(NUM_ENVS):
    sides = vis.labelled(f"foothold/{b}/window/")
    assert len(sides) == 4
    for i in range(4):
      kind, a = sides[f"foothold/{b}/window/{i}"]
      assert kind == "cylinder"
      assert _close(a["start"], s["corners"][b, i]), (b, i, a["start"], s["corners"][b, i])
      assert _close(a["end"], s["corners"][b, (i + 1) % 4])
      assert a["color"] == fc.WINDOW_COLOR


def test_map_points_at_the_sensors_hits(played):
  vis, s, _ = played
  for b in range(NUM_ENVS):
    drawn = vis.labelled(f"foothold/{b}/map/")
    h, w = s["hit"].shape[1:]
    expected = {
      (i, j)
      for i in range(0, h, fc.MAP_STRIDE)
      for j in range(0, w, fc.MAP_STRIDE)
      if s["hit"][b, i, j]
    }
    assert len(expected) > 100
    cells = {_cell(lab): a for lab, (_, a) in drawn.items()}
    assert set(cells) == expected
    for (i, j), a in cells.items():
      assert _close(a["center"], s["hits"][b, i, j]), (b, i, j)
    # Coloured by height: the lowest point low, the highest high (the map spans a flight).
    by_z = sorted(cells.values(), key=lambda a: a["center"][2])
    assert by_z[-1]["center"][2] - by_z[0]["center"][2] > 0.1
    assert _close(by_z[0]["color"][:3], fc.MAP_LOW_RGB)
    assert _close(by_z[-1]["color"][:3], fc.MAP_HIGH_RGB)


def _cell(label: str) -> tuple[int, int]:
  """(i, j) of a map point's label ``foothold/<env>/map/<i>,<j>``."""
  i, j = label.rsplit("/", 1)[1].split(",")
  return int(i), int(j)


def test_dcm_and_stance_spheres(played):
  vis, s, _ = played
  for b in range(NUM_ENVS):
    _, dcm = vis.find(f"foothold/{b}/dcm")
    _, stance = vis.find(f"foothold/{b}/stance")
    assert _close(dcm["center"][:2], s["xi"][b])
    assert _close(dcm["center"][2], s["stance"][b, 2])
    assert _close(stance["center"], s["stance"][b])
    assert dcm["color"] == fc.DCM_COLOR and stance["color"] == fc.STANCE_COLOR
    for name, sphere in (("dcm", dcm), ("stance", stance)):
      _, pin = vis.find(f"foothold/{b}/{name}_pin")
      assert _close(pin["start"], sphere["center"])
      assert _close(pin["end"], sphere["center"] + [0.0, 0.0, fc.PIN_HEIGHT])


def test_one_env_unless_show_all(env, recording_visualizer):
  vis = recording_visualizer(env_idx=1)
  env.command_manager.debug_vis(vis)
  labels = {lab for _, lab, _ in vis.calls if lab and lab.startswith("foothold/")}
  assert labels and all(lab.startswith("foothold/1/") for lab in labels)


def _history_drawn(env, recording_visualizer, b: int) -> int:
  vis = recording_visualizer(show_all_envs=True)
  env.command_manager.debug_vis(vis)
  return len(vis.labelled(f"foothold/{b}/history/"))


def test_history_cleared_on_explicit_reset(env, recording_visualizer):
  _run_in(env, 30)
  cmd = _command(env)
  kept = cmd.target_history_w[1].clone()
  assert torch.isfinite(kept).any(dim=-1).sum() >= 2
  env.reset(env_ids=torch.tensor([0]))
  assert torch.isnan(cmd.target_history_w[0]).all()
  torch.testing.assert_close(cmd.target_history_w[1], kept, equal_nan=True)
  assert _history_drawn(env, recording_visualizer, 0) == 0
  assert _history_drawn(env, recording_visualizer, 1) >= 2
  env.reset()
  assert torch.isnan(cmd.target_history_w).all()


def test_history_cleared_on_auto_reset(env, recording_visualizer):
  _run_in(env, 30)
  cmd, robot = _command(env), env.scene["robot"]
  assert torch.isfinite(cmd.target_history_w).any(dim=-1).sum(-1).ge(1).all()
  # Env 0 lies on its side (90 deg roll): bad orientation terminates it in the next step, whose
  # auto-reset then re-initialises it; env 1 walks on.
  root = torch.cat((robot.data.root_link_pos_w, robot.data.root_link_quat_w), -1)[:1].clone()
  root[:, 3:7] = torch.tensor([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0])
  robot.write_root_state_to_sim(torch.cat((root, torch.zeros(1, 6)), -1), env_ids=torch.tensor([0]))
  kept = cmd.target_history_w[1].clone()
  env.step(torch.zeros(env.num_envs, env.action_manager.total_action_dim))
  assert bool(env.reset_terminated[0]) and not bool(env.reset_buf[1])
  assert torch.isnan(cmd.target_history_w[0]).all()
  assert torch.isfinite(cmd.target_history_w[1]).any(dim=-1).sum() >= kept.isfinite().any(-1).sum()
  assert _history_drawn(env, recording_visualizer, 0) == 0
  assert _history_drawn(env, recording_visualizer, 1) >= 2


def test_history_untouched_without_debug_vis(env):
  """Training's path: with `debug_vis` off the history is neither pushed nor cleared."""
  cmd = _command(env)
  env.reset()  # with debug_vis on: a cleared history
  cmd.cfg.debug_vis = False
  try:
    records = _run_in(env, 30, reset=False)
    assert any(len(h) for h in _expected_history(records, 0))  # swings did finish
    assert torch.isnan(cmd.target_history_w).all()
  finally:
    cmd.cfg.debug_vis = True


def test_draws_nothing_between_physics_and_the_cast(env, recording_visualizer):
  """Drawn inside a step just before `sim.sense()` (the clock moved, this step's map is not cast
  yet), the command draws nothing rather than a plan of the previous pose, and reads no ray."""
  vis = recording_visualizer(show_all_envs=True)
  sense = env.sim.sense

  def draw_then_sense():
    env.command_manager.debug_vis(vis)
    sense()

  env.sim.sense = draw_then_sense
  try:
    env.step(torch.zeros(env.num_envs, env.action_manager.total_action_dim))
  finally:
    env.sim.sense = sense
  assert not vis.labelled("foothold/")
  env.command_manager.debug_vis(vis)
  assert vis.find("foothold/0/target") and vis.find("foothold/1/target")
