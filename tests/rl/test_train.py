"""`faststair train pretrain` on CPU: checkpoints, configs, refusal to overwrite, resume."""

import pytest
import torch

from faststair.rl.checkpoints import latest_checkpoint
from faststair.rl.contract import MlpActor, PolicyContract
from faststair.rl.recipe import RunLaunches
from faststair.rl.train import TrainPretrainArgs


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
  run = tmp_path_factory.mktemp("run")
  TrainPretrainArgs(num_envs=8, iterations=3, device="cpu", run_dir=run, save_interval=2).run()
  return run


def test_first_run_writes_checkpoints_configs_and_contract(run_dir):
  stage = run_dir / "pretrain"
  assert sorted(p.name for p in stage.glob("model_*.pt")) == ["model_0.pt", "model_2.pt"]
  assert not list(stage.glob(".*.tmp"))  # atomic writes leave no temporaries
  assert (stage / "params" / "env.yaml").read_text().count("foothold") > 0
  assert (stage / "params" / "agent.yaml").exists()
  contract = PolicyContract.read(stage / "contract.json")
  assert (contract.stage, contract.robot, contract.actor_obs_dim) == ("pretrain", "g1", 1023)
  assert contract.engine == "mujoco"  # --engine auto on a CPU: the MuJoCo C engine
  assert isinstance(contract.actor, MlpActor) and contract.actor.hidden_dims == (512, 256, 128)
  assert (contract.control.control_dt, contract.control.decimation) == (0.02, 4)
  assert contract.action_dim == len(contract.action_joint_names) == 29
  # Effort limits in the metadata's joint order (mjlab's G1: 88 N m hip pitch, 50 N m ankles);
  # the G1's description gives no velocity limits.
  dep = contract.deployment
  limits = dict(zip(dep["joint_names"], dep["joint_effort_limits"], strict=True))
  assert limits["left_hip_pitch_joint"] == 88.0 and limits["right_ankle_roll_joint"] == 50.0
  assert dep["joint_velocity_limits"] is None and contract.robot_description is None
  assert list(stage.glob("events.out.tfevents.*"))
  ckpt = torch.load(stage / "model_2.pt", weights_only=False)
  assert ckpt["iter"] == 2


def test_refuses_to_overwrite_without_resume(run_dir):
  with pytest.raises(ValueError, match="already holds model_2.pt; pass --resume"):
    TrainPretrainArgs(num_envs=8, iterations=3, device="cpu", run_dir=run_dir).run()


def test_resume_continues_to_the_total(run_dir, capsys):
  before = torch.load(run_dir / "pretrain" / "model_2.pt", weights_only=False)
  agent_yaml = run_dir / "pretrain" / "params" / "agent.yaml"
  assert "update_precision: fp32" in agent_yaml.read_text()
  # The update's precision is a run option: a resume may switch it (the resolved config says so).
  TrainPretrainArgs(
    num_envs=8, iterations=5, device="cpu", run_dir=run_dir, resume=True, update_precision="bf16"
  ).run()
  assert "update_precision: bf16" in agent_yaml.read_text()
  out = capsys.readouterr().out
  assert "resuming pretrain from" in out and "[faststair] pretrain it 4/5 [########..]" in out
  # One line per iteration: rsl_rl's block and mjlab's manager tables only with --verbose.
  assert "Learning iteration" not in out and "Active Reward Terms" not in out
  found = latest_checkpoint(run_dir / "pretrain")
  path, it = found.path, found.iteration
  assert it == 4
  after = torch.load(path, weights_only=False)
  # The resumed run started from the saved weights: the optimiser's step count carries on.
  opt_before = before["optimizer_state_dict"]["state"][0]["step"]
  opt_after = after["optimizer_state_dict"]["state"][0]["step"]
  assert opt_after > opt_before
  # A finished stage is not retrained.
  TrainPretrainArgs(num_envs=8, iterations=5, device="cpu", run_dir=run_dir, resume=True).run()
  assert "5 of 5 iterations already done" in capsys.readouterr().out


def test_bad_arguments_are_named():
  with pytest.raises(ValueError, match="--device must be cpu, cuda"):
    TrainPretrainArgs(device="tpu", iterations=1).run()
  with pytest.raises(ValueError, match="unknown robot 'h1'"):
    TrainPretrainArgs(robot="h1", iterations=1).run()


def test_max_minutes_writes_a_checkpoint_stops_and_resumes(tmp_path, capsys):
  """A budget smaller than the start-up: the first iteration is trained, written and the run
  stops (long before its 1000 iterations); --resume then continues from that checkpoint."""
  args = dict(num_envs=4, device="cpu", run_dir=tmp_path, save_interval=50)
  final = TrainPretrainArgs(iterations=1000, max_minutes=0.001, **args).run()
  out = capsys.readouterr().out
  assert "--max-minutes 0.001 reached after iteration 0" in out
  assert final.name == "model_0.pt"
  assert sorted(p.name for p in (tmp_path / "pretrain").glob("model_*.pt")) == ["model_0.pt"]
  assert not list((tmp_path / "pretrain").glob(".*.tmp"))
  TrainPretrainArgs(iterations=2, resume=True, verbose=True, **args).run()
  out = capsys.readouterr().out
  assert "resuming pretrain from" in out and "Learning iteration 1/2" in out
  assert latest_checkpoint(tmp_path / "pretrain").iteration == 1
  # Each launch recorded with its options (what `chunk adopt` checks): the fresh actor's std.
  start, resume = RunLaunches.read(tmp_path / "pretrain").launches
  assert (start.first_iteration, resume.first_iteration) == (0, 1) and start.num_envs == 4
  assert start.recipe.init_std == 1.0 and resume.recipe.init_std is None
  with pytest.raises(ValueError, match="--max-minutes must be > 0, got 0"):
    TrainPretrainArgs(iterations=1, max_minutes=0, **args).run()


def test_a_checkpoint_trained_on_the_cpu_engine_evaluates_and_exports_through_mjlab(
  run_dir, tmp_path
):
  from faststair.eval.mjlab_eval import EvalFootholdArgs, run_eval
  from faststair.rl.export import export_policy

  ckpt = run_dir / "pretrain" / "model_2.pt"
  args = EvalFootholdArgs(
    policy=[f"cpu={ckpt}"], num_robots=2, duration=1.0, device="cpu", engine="mjlab", out=tmp_path
  )
  results = run_eval("foothold", args)
  assert list(results.policies) == ["cpu"] and (tmp_path / "results.json").is_file()
  onnx = export_policy(ckpt, tmp_path / "policy.onnx")
  assert onnx.stat().st_size > 100_000
