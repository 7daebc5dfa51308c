"""`faststair eval`, `sim2sim` output and `report`: numbers, files and figures, on CPU."""

import json

import numpy as np
import pytest

from faststair.eval.mjlab_eval import (
  EvalFootholdArgs,
  EvalSuccessArgs,
  EvalVelocityArgs,
  parse_policies,
)
from faststair.eval.report import write_report
from faststair.sim2sim.runner import Sim2SimArgs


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


def test_success_eval(run):
  run_dir, out = run
  res = out["success"]["policies"]
  assert set(res) == {"hold", "hold2"}
  assert set(res["hold"]) == {"checkpoint", "perception", "0.5", "2"}
  # A robot holding its default pose never reaches the far edge in a second.
  assert res["hold"]["0.5"]["success_ratio"] == 0.0
  assert (run_dir / "eval" / "success" / "success.png").stat().st_size > 10_000
  saved = json.loads((run_dir / "eval" / "success" / "results.json").read_text())
  assert saved["policies"]["hold"]["2"] == res["hold"]["2"]


def test_velocity_eval_measures_a_robot_that_does_not_walk(run):
  _, out = run
  mae = np.array(out["velocity"]["policies"]["hold"]["mae"])
  assert mae.shape == (4,) and np.isfinite(mae).all()
  # Commands drawn from [-0.3, 1.6] every 0.5 s, a standing robot: large errors.
  assert mae.mean() > 0.2


def test_foothold_eval_is_finite(run):
  _, out = run
  r = out["foothold"]["policies"]["hold"]["0.4"]
  assert r["touchdowns"] == 0 or np.isfinite(r["mean_m"])


def test_sim2sim_outputs(run):
  run_dir, out = run
  for scene in ("stairs15", "tower"):
    assert (
      (run_dir / "sim2sim" / f"{scene}.csv").read_text().startswith("t_s,cmd_vx_mps,meas_vx_mps")
    )
    assert out[scene]["control_rate_hz"] == 50.0 and out[scene]["real_time_factor"] > 0
  assert out["tower"]["steps"] == 33 and out["tower"]["reached_top"] is False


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
  assert "| hold | 0.0 % | 0.0 % |" in text
  assert "![success](eval/success/success.png)" in text


def test_report_on_an_empty_dir(tmp_path):
  with pytest.raises(ValueError, match="holds no results.json"):
    write_report(tmp_path)


def test_outcome_bookkeeping():
  import torch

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


def test_eval_both_ways(tmp_path, zero_policy):
  ckpt, _ = zero_policy
  res = EvalVelocityArgs(
    policy=[f"hold={ckpt}"],
    num_robots=2,
    duration=0.5,
    device="cpu",
    perception="both",
    out=tmp_path,
  ).run()["policies"]
  assert set(res) == {"hold", "hold (camera)"}
  assert (
    res["hold"]["perception"] == "ground-truth" and res["hold (camera)"]["perception"] == "camera"
  )
  assert all(np.isfinite(r["mae"]).all() for r in res.values())
