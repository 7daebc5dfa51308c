"""The policy contract (contract.json) as a type: what it records, migrates, refuses and builds."""

from __future__ import annotations

import dataclasses
import json
import shutil

import pytest
import torch

from faststair.rl.contract import (
  CONTRACT_FILE,
  FORMAT,
  ControlRate,
  DualExpertActor,
  MlpActor,
  PolicyContract,
  contract_path,
  load_policy,
)
from faststair.rl.export import ExpertSwitch, PolicyMetadata
from faststair.rl.lora import DualExpertModel, class_path
from faststair.utils.errors import FastStairInputError


@pytest.fixture(scope="module")
def contract(zero_policy) -> PolicyContract:
  """The stage-1 G1 contract of a real one-robot task (what `faststair train` writes)."""
  return PolicyContract.of_checkpoint(zero_policy[0])


def _unified(contract: PolicyContract) -> PolicyContract:
  return dataclasses.replace(
    contract, stage="lora", actor=DualExpertActor(hidden_dims=contract.actor.hidden_dims)
  )


def test_the_file_round_trips(contract, tmp_path):
  for c in (contract, _unified(contract)):
    assert PolicyContract.read(c.write(tmp_path)) == c
    assert json.loads((tmp_path / "contract.json").read_text())["format"] == FORMAT


def test_a_stage_directory_with_only_a_legacy_kind_json_reads(contract, zero_policy, tmp_path):
  """Runs written before the rename (checkpoints/ holds them) keep their ``kind.json``: read
  as the contract; the next write there leaves only ``contract.json``."""
  stage = tmp_path / "pretrain"
  stage.mkdir()
  shutil.copy(zero_policy[0], stage)
  (stage / "kind.json").write_text(json.dumps(contract.to_json()))
  assert contract_path(stage) == stage / "kind.json"
  assert PolicyContract.of_checkpoint(stage / zero_policy[0].name) == contract
  assert PolicyContract.read(stage / CONTRACT_FILE) == PolicyContract.read(stage) == contract
  narrow = dataclasses.replace(contract, critic_hidden_dims=(64,))
  assert narrow.write(stage) == stage / "contract.json"
  assert sorted(p.name for p in stage.glob("*.json")) == ["contract.json"]
  assert PolicyContract.of_checkpoint(stage / zero_policy[0].name) == narrow
  # Both present (a legacy file copied in by hand): contract.json is the contract.
  (stage / "kind.json").write_text(json.dumps(contract.to_json()))
  assert PolicyContract.read(stage) == narrow


def test_it_records_the_tasks_layout(contract):
  # 3 + 3 + 3 + 2 + 29 + 29 + 29 + 37 x 25 map cells: the G1 stair task's actor observation.
  assert contract.actor_obs_dim == 1023 and sum(contract.actor_obs_dims) == 1023
  assert contract.actor_obs_layout[0] == ("command", 3)  # v_x first: the LoRA switch column
  assert dict(contract.actor_obs_layout)["elevation_map"] == 37 * 25
  assert contract.control == ControlRate(control_dt=0.02, physics_dt=0.005, decimation=4)
  assert contract.distribution["class_name"] == "GaussianDistribution"


def test_a_version_1_contract_is_migrated_to_the_same_contract(contract, tmp_path):
  """The layout `faststair train` wrote before this version, from the same facts."""
  unified = _unified(contract)
  d = unified.deployment
  v1 = {
    "format": "faststair-checkpoint/1",
    "stage": "lora",
    "robot": "g1",
    "robot_description": None,
    "actor_class": "dual-expert",
    "actor_hidden_dims": list(unified.actor.hidden_dims),
    "critic_hidden_dims": list(unified.critic_hidden_dims),
    "actor_obs_terms": list(unified.actor_obs_terms),
    "actor_obs_dim": unified.actor_obs_dim,
    "critic_obs_dim": unified.critic_obs_dim,
    "action_dim": unified.action_dim,
    "switch": {"obs_index": 0, "vx": 0.8},
    "lora": {"rank": 8, "alpha": 16.0},
    "init_from": {},
    "deployment": {
      **d,
      "action_joint_names": list(unified.action_joint_names),
      "observation_dims": list(unified.actor_obs_dims),
      "control_dt": 0.02,
      "physics_dt": 0.005,
      "decimation": 4,
      "clip_actions": None,
    },
  }
  (tmp_path / "contract.json").write_text(json.dumps(v1))
  assert PolicyContract.read(tmp_path / "contract.json") == unified
  v1["stage"] = ["lora"]  # not a name: named, not a TypeError from the legacy-name lookup
  (tmp_path / "contract.json").write_text(json.dumps(v1))
  with pytest.raises(FastStairInputError, match=r"stage must be a non-empty string, got \[.lora"):
    PolicyContract.read(tmp_path / "contract.json")
  v1["stage"] = "lora"
  v1["deployment"].pop("control_dt")
  (tmp_path / "contract.json").write_text(json.dumps(v1))
  with pytest.raises(ValueError, match="faststair-checkpoint/1 contract that lacks 'control_dt'"):
    PolicyContract.read(tmp_path / "contract.json")


def test_the_stage_decides_the_actor_type(contract):
  with pytest.raises(ValueError, match="stage 'pretrain' cannot have a dual-expert actor"):
    dataclasses.replace(contract, actor=DualExpertActor(hidden_dims=(512, 256, 128)))
  with pytest.raises(ValueError, match="stage 'lora' cannot have a mlp actor"):
    dataclasses.replace(contract, stage="lora")
  with pytest.raises(ValueError, match="unknown stage 'pretrained'"):
    dataclasses.replace(contract, stage="pretrained")


def test_it_builds_the_actor_it_describes(contract):
  mlp = contract.build_actor()
  layers = [m for m in mlp.mlp if isinstance(m, torch.nn.Linear)]
  assert [(m.in_features, m.out_features) for m in layers] == [
    (1023, 512), (512, 256), (256, 128), (128, 29),
  ]  # fmt: skip
  fused = _unified(dataclasses.replace(contract, actor=MlpActor(hidden_dims=(64, 32))))
  fused = dataclasses.replace(fused, actor=dataclasses.replace(fused.actor, switch_vx=0.5))
  net = fused.build_actor()
  assert isinstance(net, DualExpertModel)
  assert (net.switch_index, net.switch_vx, net.lora_rank, net.lora_alpha) == (0, 0.5, 8, 16.0)
  assert net.mlp_high[0].base.in_features == 1023 and net.mlp_high[0].base.out_features == 64


def test_the_runner_config_has_the_contracts_networks(contract):
  cfg = _unified(contract).runner_cfg()
  assert cfg.actor.class_name == class_path(DualExpertModel)
  assert tuple(cfg.actor.hidden_dims) == contract.actor.hidden_dims
  assert cfg.num_steps_per_env == 24  # the stage's PPO settings at the G1's 50 Hz
  wide = dataclasses.replace(contract, actor=MlpActor(hidden_dims=(1024, 256, 128)))
  assert tuple(wide.runner_cfg().actor.hidden_dims) == (1024, 256, 128)
  assert wide.runner_cfg().actor.class_name != class_path(DualExpertModel)


def test_onnx_metadata_carries_what_sim2sim_reads(contract, zero_policy):
  meta = PolicyMetadata.of_contract(_unified(contract), zero_policy[0])
  assert meta.stage == "lora" and meta.switch == ExpertSwitch(obs_index=0, vx=0.8)
  props = meta.to_onnx_props()
  assert json.loads(props["switch"]) == {"obs_index": 0, "vx": 0.8}
  assert json.loads(props["decimation"]) == 4 and props["control_rate_hz"] == "50.0"
  assert json.loads(props["observation_layout"])[-1] == [contract.actor_obs_terms[-1], 925]
  assert PolicyMetadata.of_contract(contract, zero_policy[0]).switch is None
  # A deployment field the contract lacks is named with its contract.json, before any export.
  short = dataclasses.replace(
    contract, deployment={k: v for k, v in contract.deployment.items() if k != "joint_damping"}
  )
  with pytest.raises(ValueError, match=r"contract.json: the field 'deployment.joint_damping' is"):
    PolicyMetadata.of_contract(short, zero_policy[0])


def test_weights_of_another_layout_are_named(contract, zero_policy):
  actor, loaded = load_policy(zero_policy[0])
  assert loaded == contract and not actor.training
  state = {"actor_state_dict": actor.state_dict()}
  wider = dataclasses.replace(contract, actor_obs_dims=(*contract.actor_obs_dims[:-1], 951))
  with pytest.raises(ValueError, match=r"match its policy contract \(g1 / pretrain, 1049 inputs"):
    wider.check_weights(state, zero_policy[0])
  contract.check_weights(state, zero_policy[0])


def test_malformed_fields_are_named(contract, tmp_path):
  good = contract.to_json()
  cases = [
    (("actor", "hidden_dims"), "512", r"actor.hidden_dims must be a list of integers >= 1"),
    (("actor", "hidden_dims"), [], r"actor.hidden_dims must be a non-empty list of integers"),
    (("observations", "actor", "dims"), [3, 2.7], r"actor.dims must be a list of integers >= 1"),
    (("observations", "actor", "terms"), "ab", r"terms must be a non-empty list of non-empty"),
    (("robot",), None, r"robot must be a non-empty string, got None"),
    (("control", "decimation"), 4.0, r"control.decimation must be an integer >= 1, got 4.0"),
    (("critic", "hidden_dims"), [-1], r"critic.hidden_dims must be a list of integers >= 1"),
    (("actions", "joint_names"), "jj", r"joint_names must be a non-empty list of non-empty"),
    (("engine",), "warp", r"engine must be one of \['mjlab', 'mujoco'\], got 'warp'"),
    (("actor", "type"), "rnn", r"actor.type must be one of \['mlp', 'dual-expert'\]"),
  ]
  for keys, value, message in cases:
    d = json.loads(json.dumps(good))
    node = d
    for k in keys[:-1]:
      node = node[k]
    node[keys[-1]] = value
    (tmp_path / "contract.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match="contract.json: .*" + message):
      PolicyContract.read(tmp_path / "contract.json")
  d = dict(good)
  del d["distribution"]
  (tmp_path / "contract.json").write_text(json.dumps(d))
  with pytest.raises(ValueError, match="contract.json: the field 'distribution' is missing"):
    PolicyContract.read(tmp_path / "contract.json")


def test_the_renamed_ablation_of_a_version_1_run_is_migrated(contract, tmp_path):
  wide = dataclasses.replace(contract, stage="stage1-only")
  v1 = {
    "format": "faststair-checkpoint/1",
    "stage": "pretrained",
    "robot": "g1",
    "actor_class": "mlp",
    "actor_hidden_dims": list(wide.actor.hidden_dims),
    "critic_hidden_dims": list(wide.critic_hidden_dims),
    "actor_obs_terms": list(wide.actor_obs_terms),
    "critic_obs_dim": wide.critic_obs_dim,
    "action_dim": wide.action_dim,
    "deployment": {
      **wide.deployment,
      "action_joint_names": list(wide.action_joint_names),
      "observation_dims": list(wide.actor_obs_dims),
      "control_dt": 0.02,
      "physics_dt": 0.005,
    },
  }
  (tmp_path / "contract.json").write_text(json.dumps(v1))
  assert PolicyContract.read(tmp_path / "contract.json") == wide


def test_weights_of_other_hidden_layers_or_branches_are_named(contract, zero_policy):
  actor, _ = load_policy(zero_policy[0])
  state = {"actor_state_dict": actor.state_dict()}
  narrow = dataclasses.replace(contract, actor=MlpActor(hidden_dims=(512, 128)))
  with pytest.raises(ValueError, match=r"hidden layers \[512, 256, 128\], the contract says"):
    narrow.check_weights(state, zero_policy[0])
  with pytest.raises(ValueError, match=r"networks \['mlp'\], a dual-expert actor's are"):
    _unified(contract).check_weights(state, zero_policy[0])


def test_a_runner_config_refuses_settings_rsl_rl_would_drop(contract):
  fused = _unified(contract)
  # A clip other than rsl_rl's default (None), so a runner config that dropped it would show.
  clipped = dataclasses.replace(fused, clip_actions=2.5)
  assert clipped.runner_cfg().clip_actions == 2.5
  other = dataclasses.replace(fused, actor=dataclasses.replace(fused.actor, switch_vx=0.5))
  with pytest.raises(ValueError, match="only the default switch and LoRA settings"):
    other.runner_cfg()
