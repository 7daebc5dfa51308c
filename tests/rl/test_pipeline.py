"""The whole chain on CPU: pipeline (resumable), stage checks, LoRA fusion of real experts,
ONNX export parity on both sides of the switch; pipeline.json as a type (`PipelineSummary`)."""

import json
import shutil
import time

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from faststair.rl.contract import DualExpertActor, PolicyContract, load_policy
from faststair.rl.export import ExpertSwitch, PolicyMetadata, export_policy
from faststair.rl.pipeline import PipelineArgs, PipelineSummary
from faststair.rl.train import TrainLoraArgs
from faststair.utils.clock import process_started_monotonic

BUDGET = {"pretrain": 2, "expert-low": 1, "expert-high": 1, "lora": 1}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
  run_dir = tmp_path_factory.mktemp("pipeline")
  finals = PipelineArgs(run_dir=run_dir, device="cpu", iterations=BUDGET).run()
  return run_dir, finals


def test_pipeline_writes_every_stage_and_the_policy(run):
  run_dir, finals = run
  summary = PipelineSummary.read(run_dir / "pipeline.json")
  assert list(summary.stages) == ["pretrain", "expert-low", "expert-high", "lora"]
  assert summary.budgets == BUDGET and summary.stages["lora"] == str(finals["lora"])
  for stage, path in finals.items():
    assert path.parent == run_dir / stage and PolicyContract.of_checkpoint(path).stage == stage
  lora = PolicyContract.of_checkpoint(finals["lora"])
  assert isinstance(lora.actor, DualExpertActor)
  assert (lora.actor.lora_rank, lora.actor.lora_alpha, lora.actor.switch_vx) == (8, 16.0, 0.8)
  low = PolicyContract.of_checkpoint(finals["expert-low"])
  assert lora.actor.hidden_dims == low.actor.hidden_dims
  assert lora.init_from["expert-low"] == str(finals["expert-low"].resolve())
  assert (run_dir / "policy.onnx").is_file()


def test_rerun_skips_finished_stages_and_resumes_the_missing_one(run, capsys):
  run_dir, finals = run
  mtimes = {s: p.stat().st_mtime_ns for s, p in finals.items()}
  shutil.rmtree(run_dir / "lora")  # as if the run had been interrupted before stage 3
  again = PipelineArgs(run_dir=run_dir, device="cpu", iterations=BUDGET).run()
  out = capsys.readouterr().out
  for stage in ("pretrain", "expert-low", "expert-high"):
    assert f"{stage}: {BUDGET[stage]} of {BUDGET[stage]} iterations already done" in out
    assert again[stage].stat().st_mtime_ns == mtimes[stage]
  assert "fusing" in out and again["lora"].is_file()


def test_fused_network_reproduces_the_real_experts(run):
  _, finals = run
  low, _ = load_policy(finals["expert-low"])
  high, _ = load_policy(finals["expert-high"])
  contract = PolicyContract.of_checkpoint(finals["lora"])
  fused = contract.build_actor()
  ckpt = {s: torch.load(finals[s], weights_only=False) for s in ("expert-low", "expert-high")}
  fused.load_experts(
    ckpt["expert-low"]["actor_state_dict"], ckpt["expert-high"]["actor_state_dict"]
  )
  x = torch.randn(6, contract.actor_obs_dim)
  x[:, 0] = torch.tensor([-0.3, 0.3, 0.8, 0.85, 1.2, 1.6])
  obs = TensorDict({"actor": x}, batch_size=[6])
  with torch.no_grad():
    out = fused(obs)
    assert torch.equal(out[:3], low(obs)[:3]) and torch.equal(out[3:], high(obs)[3:])


def test_export_matches_torch_on_both_sides_of_the_switch(run, tmp_path):
  import onnxruntime as ort

  _, finals = run
  path = export_policy(finals["lora"], tmp_path / "policy.onnx")
  actor, contract = load_policy(finals["lora"])
  sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
  for vx in (0.4, 1.2):
    x = torch.randn(1, contract.actor_obs_dim)
    x[0, 0] = vx
    with torch.no_grad():
      ref = actor(TensorDict({"actor": x}, batch_size=[1])).numpy()
    np.testing.assert_allclose(sess.run(None, {"obs": x.numpy()})[0], ref, atol=1e-5)
  meta = PolicyMetadata.from_onnx(path)
  assert len(meta.joint_names) == len(meta.default_joint_pos) == contract.action_dim == 29
  assert len(meta.joint_stiffness) == 29 and meta.control.hz == 50.0
  assert meta.observation_layout == contract.actor_obs_layout
  assert meta.action_joint_names == contract.action_joint_names
  assert meta.switch == ExpertSwitch(obs_index=0, vx=0.8) and meta.stage == "lora"


def test_wrong_checkpoint_kinds_are_refused_before_training(run, tmp_path):
  _, finals = run
  with pytest.raises(
    ValueError, match="needs a checkpoint of stage 'expert-low'.*is of stage 'pretrain'"
  ):
    TrainLoraArgs(
      low=finals["pretrain"], high=finals["expert-high"], run_dir=tmp_path, device="cpu"
    ).run()
  with pytest.raises(FileNotFoundError, match="checkpoint not found"):
    TrainLoraArgs(
      low=tmp_path / "x.pt", high=finals["expert-high"], run_dir=tmp_path, device="cpu"
    ).run()


SUMMARY = PipelineSummary(
  preset="paper",
  budgets={"pretrain": 6000, "expert-low": 3000, "expert-high": 3000, "lora": 0},
  stages={"pretrain": "runs/x/pretrain/model_5999.pt", "expert-low": "runs/x/expert-low/m.pt"},
  policy="runs/x/policy.onnx",
)


def test_the_pipeline_summary_round_trips(tmp_path):
  path = SUMMARY.write(tmp_path)
  assert path == tmp_path / "pipeline.json"
  back = PipelineSummary.read(path)
  assert back == SUMMARY
  # The stages in training order, as the run wrote them.
  assert list(back.stages) == ["pretrain", "expert-low"]


@pytest.mark.parametrize("field", ["preset", "budgets", "stages", "policy"])
def test_a_missing_summary_field_names_the_file_and_the_field(field, tmp_path):
  d = SUMMARY.to_json()
  del d[field]
  (tmp_path / "pipeline.json").write_text(json.dumps(d))
  with pytest.raises(ValueError, match=rf"pipeline\.json: the field '{field}' is missing"):
    PipelineSummary.read(tmp_path / "pipeline.json")


@pytest.mark.parametrize(
  ("field", "value", "message"),
  [
    ("preset", "huge", r"preset must be one of \['smoke', 'cpu', 'paper'\], got 'huge'"),
    ("budgets", {"pretrain": 1.5}, r"budgets.pretrain must be an integer >= 0, got 1.5"),
    ("stages", {"pretrain": ""}, r"stages.pretrain must be a non-empty string"),
    ("budgets", {"pretrain": 1}, r"stages \['expert-low'\] have no entry in budgets"),
  ],
)
def test_a_malformed_summary_field_names_the_file_and_the_field(field, value, message, tmp_path):
  (tmp_path / "pipeline.json").write_text(json.dumps(SUMMARY.to_json() | {field: value}))
  with pytest.raises(ValueError, match=r"pipeline\.json: " + message):
    PipelineSummary.read(tmp_path / "pipeline.json")


def test_iterations_for_a_stage_the_run_does_not_train_are_named(tmp_path):
  from faststair.utils.errors import FastStairInputError

  with pytest.raises(FastStairInputError, match=r"does not train \['amp'\]"):
    PipelineArgs(run_dir=tmp_path, device="cpu", iterations={"amp": 2}).run()
  assert not any(tmp_path.iterdir())  # refused before any stage ran


def test_a_time_budget_stops_the_run_inside_a_stage_and_the_same_command_resumes(tmp_path, capsys):
  """--max-minutes shorter than a stage: that stage writes a checkpoint short of its budget and
  the run ends there, before the next stage or the export; without it, the run goes on."""
  budget = {"pretrain": 3, "expert-low": 1, "expert-high": 1, "lora": 1}
  args = dict(run_dir=tmp_path, device="cpu", iterations=budget)
  finals = PipelineArgs(max_minutes=0.01, **args).run()
  out = capsys.readouterr().out
  assert list(finals) == ["pretrain"] and finals["pretrain"].name != "model_2.pt"
  assert "--max-minutes 0.01 reached in stage pretrain" in out
  assert "run the same command to continue" in out
  assert not (tmp_path / "expert-low").exists() and not (tmp_path / "policy.onnx").exists()
  assert not (tmp_path / "pipeline.json").exists()
  again = PipelineArgs(**args).run()
  assert again["pretrain"].name == "model_2.pt" and (tmp_path / "policy.onnx").is_file()
  assert "resuming pretrain from" in capsys.readouterr().out


def test_a_budget_too_short_for_the_next_stage_ends_the_run_before_it(
  tmp_path, monkeypatch, capsys
):
  """Stage 1 finishes inside --max-minutes and the next stage starts; after it, (on the
  pipeline's clock) less time is left than a stage's start-up and one iteration: the stage after
  is not started (`train` would build its envs and run an iteration past the budget before its
  first check)."""
  import re

  import faststair.rl.pipeline as pipeline

  offset = [0.0]
  monkeypatch.setattr(pipeline, "_now", lambda: time.monotonic() + offset[0])
  real, costs = pipeline._start_cost_s, []

  def then_late(stage_dir, wall_s, iterations):
    costs.append(real(stage_dir, wall_s, iterations))
    if len(costs) == 2:  # expert-low done: 1 s of the 30 minutes left
      offset[0] = 60.0 * 30 - (time.monotonic() - process_started_monotonic()) - 1.0
    return costs[-1]

  monkeypatch.setattr(pipeline, "_start_cost_s", then_late)
  budget = {"pretrain": 1, "expert-low": 1, "expert-high": 1, "lora": 1}
  finals = PipelineArgs(run_dir=tmp_path, device="cpu", iterations=budget, max_minutes=30).run()
  out = capsys.readouterr().out
  assert list(finals) == ["pretrain", "expert-low"]
  (needed,) = re.findall(r"[01] s left, stage expert-high needs ~(\d+) s", out)
  assert 0 < int(needed) == round(costs[-1]) < 1500  # its own start-up, not the 30 min jump
  assert not (tmp_path / "expert-high").exists() and not (tmp_path / "policy.onnx").exists()


def test_every_preset_trains_the_recipe_and_cpu_leaves_out_the_perturbations():
  """The presets differ in scale only: each stage gets the run's options as given (the walk
  levers and PPO at their defaults, the recipe), and the CPU preset's disturbance scale 0
  stands in only where --disturbance-scale is not given."""
  from faststair.rl.pipeline import PRESETS
  from faststair.tasks.walk_levers import WalkLevers

  assert set(PRESETS) == {"smoke", "cpu", "paper"}
  assert (PRESETS["cpu"].num_envs, PRESETS["paper"].num_envs) == (512, 4096)
  given = PipelineArgs(disturbance_scale=0.5)
  for name, preset in PRESETS.items():
    options = preset.run_options(PipelineArgs())
    assert options["walk"] == WalkLevers() and options["init_std"] is None, name
    want = 0.0 if name == "cpu" else 1.0
    assert options["disturbance_scale"] == want, name
    assert preset.run_options(given)["disturbance_scale"] == 0.5, name
