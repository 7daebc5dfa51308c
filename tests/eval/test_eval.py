"""`faststair eval`, `sim2sim` output and `report`: numbers, files and figures, on CPU."""

import re

import numpy as np
import pytest
import torch

from faststair.eval import staircase
from faststair.eval.mjlab_eval import (
  EvalFootholdArgs,
  EvalSuccessArgs,
  EvalVelocityArgs,
  parse_policies,
  rollout,
)
from faststair.eval.report import write_report
from faststair.eval.results import EvalResults, SpeedsRun, SuccessEval, SuccessPoint
from faststair.rl.sim2sim_result import Sim2SimResult
from faststair.sim2sim.command import Sim2SimArgs


def test_parse_policies(tmp_path, zero_policy):
  ckpt, _ = zero_policy
  assert parse_policies([f"a={ckpt}", str(ckpt)]) == {"a": ckpt, "pretrain": ckpt}
  with pytest.raises(FileNotFoundError, match="checkpoint not found"):
    parse_policies([f"x={tmp_path / 'nope.pt'}"])
  with pytest.raises(ValueError, match="given twice"):
    parse_policies([f"a={ckpt}", f"a={ckpt}"])
  with pytest.raises(ValueError, match="at least one --policy"):
    parse_policies([])


@pytest.fixture(scope="module")
def run(tmp_path_factory, zero_policy):
  """All three evals and both sim2sim scenes for two copies of the default-pose policy."""
  ckpt, onnx = zero_policy
  run = tmp_path_factory.mktemp("report_run")
  common = dict(policy=[f"hold={ckpt}", f"hold2={ckpt}"], num_robots=4, duration=1.0, device="cpu")
  out = {
    "success": EvalSuccessArgs(**common, speeds=(0.5, 2.0), out=run / "eval" / "success").run(),
    "velocity": EvalVelocityArgs(**common, resample_s=0.5, out=run / "eval" / "velocity").run(),
    "foothold": EvalFootholdArgs(**common, speeds=(0.4,), out=run / "eval" / "foothold").run(),
    "stairs15": Sim2SimArgs(policy=onnx, duration=1.0, out=run / "sim2sim").run(),
    "tower": Sim2SimArgs(policy=onnx, scene="tower", duration=1.0, out=run / "sim2sim").run(),
  }
  return run, out


FIGURE_SIZE = (770, 440)
"""The eval figures' size in pixels: 7 x 4 in at 110 dpi."""


def test_success_eval(run, figure):
  run_dir, out = run
  res = out["success"].policies
  assert set(res) == {"hold", "hold2"}
  assert list(res["hold"].by_speed) == [0.5, 2.0] and res["hold"].perception == "ground-truth"
  assert res["hold"].engine == "mujoco"  # --engine auto on a CPU device, as recorded
  # A robot holding its default pose never reaches the far edge in a second (and a robot that
  # does counts: `test_scripted_robots_outcomes`).
  assert all(res[p].by_speed[v].success_ratio == 0.0 for p in res for v in (0.5, 2.0))
  # 0 % everywhere: no bars, only the legend's swatches are in the policies' colours.
  px = figure(run_dir / "eval" / "success" / "success.png", size=FIGURE_SIZE)
  assert 0 < px.share("C0") < 1e-3 and 0 < px.share("C1") < 1e-3
  assert EvalResults.read(run_dir / "eval" / "success" / "results.json") == out["success"]


def test_success_figure_draws_each_policys_ratios(tmp_path, figure):
  """Bars in each policy's colour, their area in proportion to its ratios (no simulation)."""
  from faststair.eval.figures import plot_success

  def run(ratios):
    speeds = zip((0.5, 2.0), ratios, strict=True)
    points = {v: SuccessPoint(success_ratio=r, fall_ratio=0.0) for v, r in speeds}
    return SpeedsRun(checkpoint="x.pt", perception="ground-truth", by_speed=points)

  results = EvalResults.of_run(
    "",
    {"num_robots": 10, "duration": 20.0, "step_height": 0.25, "tread": 0.3},
    SuccessEval(direction="up", policies={"a": run((1.0, 0.5)), "b": run((0.25, 0.0))}),
  )
  plot_success(results, tmp_path / "s.png")
  px = figure(tmp_path / "s.png", size=FIGURE_SIZE, colours=("C0", "C1"), min_share=2e-3)
  # a's bars add up to 150 %, b's to 25 %: six times the area (less for the shared legend).
  assert 4 < px.share("C0") / px.share("C1") < 6.5


def test_velocity_eval_measures_a_robot_that_does_not_walk(run, figure):
  run_dir, out = run
  mae = np.array(out["velocity"].policies["hold"].mae)
  assert mae.shape == (4,) and np.isfinite(mae).all()
  # Commands drawn from [-0.3, 1.6] every 0.5 s, a standing robot: large errors.
  assert mae.mean() > 0.2
  # One box per policy, with matplotlib's orange median lines.
  figure(run_dir / "eval" / "velocity" / "velocity.png", size=FIGURE_SIZE, colours=("C1",))


def test_foothold_eval_measures_a_robot_that_does_not_step(run, figure):
  run_dir, out = run
  for policy in ("hold", "hold2"):
    r = out["foothold"].policies[policy].by_speed[0.4]
    # The robots are spawned just above the ground: their feet touch down as they settle, but
    # where they stood, not on the planner's targets a step (v T, ~0.16 m at 0.4 m/s) ahead.
    assert r.touchdowns > 0 and 0 <= r.late_touchdowns <= r.touchdowns
    assert 0.1 < r.mean_m < 0.5
  # Both policies' bars are drawn, in their colours.
  figure(
    run_dir / "eval" / "foothold" / "foothold.png",
    size=FIGURE_SIZE,
    colours=("C0", "C1"),
    min_share=5e-3,
  )


def test_sim2sim_outputs(run, figure):
  run_dir, out = run
  for scene in ("stairs15", "tower"):
    assert (
      (run_dir / "sim2sim" / f"{scene}.csv").read_text().startswith("t_s,cmd_vx_mps,meas_vx_mps")
    )
    # 11 x 4 in at 110 dpi: commanded (C0) and measured (C1) velocity, the base's height (C0).
    figure(run_dir / "sim2sim" / f"{scene}.png", size=(1210, 440), colours=("C0", "C1"))
    assert out[scene].control_rate_hz == 50.0 and out[scene].real_time_factor > 0
    assert Sim2SimResult.read(run_dir / "sim2sim" / f"{scene}.json") == out[scene]
  assert out["tower"].outcome.steps == 33 and out["tower"].outcome.reached_top is False


def test_report_gathers_everything(run):
  run_dir, _ = run
  text = write_report(run_dir).read_text()
  for heading in (
    "Traversal success",
    "Velocity tracking",
    "Foothold tracking",
    "Tower: 33 steps",
    "MuJoCo sim-to-sim",
  ):
    assert heading in text
  # Each policy with its engine; each speed's success with the median reach in brackets: a
  # robot that holds its pose stays within its spawn square (+-0.5 m) of the 5 m staircase.
  cell = r"0\.0 % \(0\.[0-7] m\)"
  assert re.search(rf"\| hold on MuJoCo C \| {cell} \| {cell} \|", text)
  assert "In brackets: the median reach" in text and "to 5 m, the success line" in text
  assert "## Evaluation (`faststair eval`)" in text
  assert "![success](eval/success/success.png)" in text


def test_report_on_an_empty_dir(tmp_path):
  with pytest.raises(ValueError, match="holds no results.json"):
    write_report(tmp_path)


def test_outcome_bookkeeping():
  from faststair.eval.mjlab_eval import update_outcome

  f = torch.zeros(4, dtype=torch.bool)
  alive, success, fell = ~f, f.clone(), f.clone()
  # Step 1: robot 0 reaches the edge, robot 1 falls, robot 2 times out, robot 3 walks on.
  reached = torch.tensor([True, False, False, False])
  terminated = torch.tensor([False, True, False, False])
  truncated = torch.tensor([False, False, True, False])
  alive, success, fell = update_outcome(alive, success, fell, reached, terminated, truncated)
  assert success.tolist() == [True, False, False, False]
  assert fell.tolist() == [False, True, False, False]
  assert alive.tolist() == [False, False, False, True]
  # Step 2: after their resets nothing changes for the decided ones; robot 3 falls.
  everyone = torch.ones(4, dtype=torch.bool)
  alive, success, fell = update_outcome(alive, success, fell, everyone, everyone, f)
  assert success.tolist() == [True, False, False, False]
  assert fell.tolist() == [False, True, False, True]
  assert not alive.any()


def test_reach_bookkeeping():
  from faststair.eval.mjlab_eval import update_reach

  reach = torch.tensor([0.0, 1.0, 2.0])
  # robot 0 moves out to 0.4 m, 1 comes back in (its farthest stays), 2 is reset this step
  # (its base is the next episode's, at 0.1 m from the centre: not counted)
  count = torch.tensor([True, True, False])
  reach = update_reach(reach, torch.tensor([0.4, 0.7, 0.1]), count)
  assert reach.tolist() == pytest.approx([0.4, 1.0, 2.0])
  reach = update_reach(reach, torch.tensor([1.5, 1.2, 3.0]), torch.tensor([True, True, False]))
  assert reach.tolist() == pytest.approx([1.5, 1.2, 2.0])


def _scripted_root(env, step: int, start: torch.Tensor) -> None:
  """Write the root states of scripted robots before control step `step` (from 0): robot 0 is
  carried outward along +x, 0.25 m a step, upright over the flights, until past the far edge;
  1 is left alone (it holds its default pose); 2 is turned upside down (a fall); 3 is carried
  like 0 but held 0.5 m inside the edge. `start` ``[N, 3]``: their positions after the reset."""
  origin = env.scene.env_origins
  gen = env.scene.terrain.cfg.terrain_generator
  # The flights span |x|, |y| < size / 2 - border around the staircase's centre.
  edge = gen.size[0] / 2 - next(iter(gen.sub_terrains.values())).border_width
  state = torch.zeros(env.num_envs, 13)  # at rest
  state[:, :3], state[:, 3] = start, 1.0  # upright, facing +x
  state[[0, 3], 0] = start[[0, 3], 0] + 0.25 * (step + 1)
  state[3, 0] = state[3, 0].clamp(max=origin[3, 0] + edge - 0.5)
  state[[0, 3], 2] = origin[[0, 3], 2] + 5.0  # above the top tread
  state[2, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # rolled by 180 degrees
  ids = torch.tensor([0, 2, 3])
  env.scene["robot"].write_root_state_to_sim(state[ids], env_ids=ids)


def test_scripted_robots_outcomes(zero_policy):
  """Success is detected: a robot carried past the far edge succeeds, and does not count as a
  fall; one that stands, or stops short of the edge, does neither; one turned over falls."""
  ckpt, _ = zero_policy
  start, calls = None, 0

  def act(env, obs):
    nonlocal start, calls
    if start is None:
      start = env.scene["robot"].data.root_link_pos_w.clone()
    _scripted_root(env, calls, start)
    calls += 1
    return torch.zeros(env.num_envs, env.action_manager.total_action_dim)

  args = EvalSuccessArgs(num_robots=4, duration=0.6, device="cpu")
  r = rollout(args, ckpt, vx=(0.5, 0.5), act=act)
  assert calls == 30  # once per control step, in place of the actor
  assert r["success"].tolist() == [True, False, False, False]
  assert r["fell"].tolist() == [False, False, True, False]
  # The reach: 0 carried to the first step past the edge (+0.25 m a step), 3 held 0.5 m
  # inside it, 1 and 2 (which fell in its first step) in their spawn square (+-0.5 m).
  reach, edge = r["reach_m"], staircase.EDGE_M
  assert edge <= reach[0] < edge + 0.3 and reach[3] == pytest.approx(edge - 0.5, abs=1e-3)
  assert reach[1] < 0.75 and reach[2] < 0.75


def test_eval_both_ways(tmp_path, zero_policy):
  ckpt, _ = zero_policy
  args = EvalVelocityArgs(
    policy=[f"hold={ckpt}"],
    num_robots=2,
    duration=0.5,
    device="cpu",
    perception="both",
    out=tmp_path,
  )
  res = args.run().policies
  assert set(res) == {"hold", "hold (camera)"}
  assert res["hold"].perception == "ground-truth" and res["hold (camera)"].perception == "camera"
  assert all(np.isfinite(r.mae).all() for r in res.values())


def _touchdown_script(steps):
  """Run `update_touchdowns` over scripted steps of one robot; each step is (swing_left,
  target xy, (left down, right down) after the step, (left xy, right xy) after the step).
  Returns the counted (foot, error, late) touchdowns in order."""
  from faststair.eval.mjlab_eval import update_touchdowns

  planned = torch.full((1, 2, 2), torch.nan)
  was_down = torch.tensor([[True, True]])
  out = []
  for swing_left, target, down, feet in steps:
    down = torch.tensor([down])
    planned, err, late = update_touchdowns(
      planned,
      torch.tensor([target]),
      torch.tensor([swing_left]),
      was_down,
      down,
      torch.tensor([feet]),
      torch.tensor([True]),
    )
    out += [(f, float(err[0, f]), bool(late[0, f])) for f in (0, 1) if not err[0, f].isnan()]
    was_down = down
  return out


def test_late_landing_counts_against_its_own_swing_target():
  """A left foot that lands after the clock has switched to the right swing is compared with
  the last target planned for the left swing (not dropped, not the right swing's target), and
  counted once however its contact chatters."""
  left_t0, left_t1, right_t = (0.30, 0.10), (0.34, 0.12), (0.70, -0.10)
  left_land, right_land = (0.40, 0.09), (0.66, -0.13)
  stand = (0.0, -0.10)
  counted = _touchdown_script(
    [
      # Left swing: lifted, target re-planned from t0 to t1 while in the air.
      (True, left_t0, (False, True), ((0.1, 0.1), stand)),
      (True, left_t1, (False, True), ((0.2, 0.1), stand)),
      # The clock switches to the right swing; the left foot lands one step late.
      (False, right_t, (True, True), (left_land, stand)),
      # Contact chatter: the left sole bounces; one landing, counted once.
      (False, right_t, (False, True), (left_land, stand)),
      (False, right_t, (True, True), (left_land, stand)),
      # The right foot lifts and lands on time, within its swing.
      (False, right_t, (True, False), (left_land, (0.3, -0.1))),
      (False, right_t, (True, True), (left_land, right_land)),
    ]
  )
  assert [(f, late) for f, _, late in counted] == [(0, True), (1, False)]
  np.testing.assert_allclose(counted[0][1], np.hypot(*np.subtract(left_land, left_t1)), rtol=1e-5)
  np.testing.assert_allclose(counted[1][1], np.hypot(*np.subtract(right_land, right_t)), rtol=1e-5)


def test_touchdown_bookkeeping_masks():
  """No target before a foot's first swing; robots outside `count` are not counted; a foot
  keeps its latched target over the other foot's whole swing."""
  from faststair.eval.mjlab_eval import update_touchdowns

  # The right foot touches down during the first (left) swing: it has no swing target yet.
  assert (
    _touchdown_script(
      [
        (True, (0.3, 0.1), (True, False), ((0, 0), (0, 0))),
        (True, (0.3, 0.1), (True, True), ((0, 0), (0.05, 0))),
      ]
    )
    == []
  )
  # Two robots, the left foot lands long after its swing for both; only robot 0 counts.
  planned = torch.tensor([[[0.3, 0.1], [0.0, -0.1]], [[0.5, 0.1], [0.0, -0.1]]])
  feet = torch.tensor([[[0.3, 0.2], [0.0, -0.1]], [[0.5, 0.4], [0.0, -0.1]]])
  _, err, late = update_touchdowns(
    planned,
    torch.tensor([[0.9, -0.1], [0.9, -0.1]]),
    torch.tensor([False, False]),
    torch.tensor([[False, False], [False, False]]),
    torch.tensor([[True, False], [True, False]]),
    feet,
    torch.tensor([True, False]),
  )
  np.testing.assert_allclose(err[0, 0].item(), torch.linalg.norm(feet[0, 0] - planned[0, 0]))
  assert err[1].isnan().all() and err[0, 1].isnan()
  assert late.tolist() == [[True, False], [False, False]]


def test_flat_ground_velocity_eval_is_one_wide_flat_patch(zero_policy, tmp_path):
  """``eval velocity --terrain flat`` (milestone M1): one 48 m flat patch, so a robot walks
  for the whole episode. The default-pose policy's actions ignore the command, so its robots
  move alike under 0 and 0.5 m/s commands (settling from the spawn: |v| ~ 0.25 m/s), and per
  robot 0.5 - MAE(0) <= MAE(0.5) <= 0.5 + MAE(0) (the triangle inequality, step by step)."""
  from faststair.eval.mjlab_eval import eval_env_cfg
  from faststair.rl.contract import PolicyContract

  ckpt, _ = zero_policy
  args = EvalVelocityArgs(
    policy=[f"hold={ckpt}"], num_robots=3, duration=1.0, device="cpu", terrain="flat",
    vx_range=(0.5, 0.5), out=tmp_path / "eval",
  )  # fmt: skip
  cfg, edge = eval_env_cfg(
    args, PolicyContract.of_checkpoint(ckpt), up=True, vx=(0.5, 0.5), resample_s=3.0,
    terrain="flat",
  )  # fmt: skip
  gen = cfg.scene.terrain.terrain_generator
  assert list(gen.sub_terrains) == ["flat"] and gen.size == (48.0, 48.0) and edge == 23.0
  run = args.run().policies["hold"]
  assert run.fall_ratio == 0.0 and len(run.mae) == 3
  still = rollout(args, ckpt, vx=(0.0, 0.0), resample_s=3.0, terrain="flat")["velocity_mae"]
  assert (still > 0.0).all() and not np.allclose(run.mae, still)
  assert (np.abs(np.array(run.mae) - 0.5) <= still + 1e-4).all()
