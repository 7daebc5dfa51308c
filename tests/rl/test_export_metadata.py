"""An exported policy's ONNX metadata as a type (`PolicyMetadata`): what export writes reads
back equal; a missing or malformed entry, or a foreign ONNX file, is an error naming the file
and the entry."""

from __future__ import annotations

import json

import onnx
import pytest

from faststair.rl.contract import ControlRate, PolicyContract
from faststair.rl.export import PolicyMetadata


def _rewrite(src, dst, *, drop=(), **values) -> None:
  """Copy the ONNX file `src` to `dst` without the entries `drop` and with `values` (text, as
  stored) in place of others'."""
  model = onnx.load(str(src))
  kept = [e for e in model.metadata_props if e.key not in drop]
  del model.metadata_props[:]
  for e in kept:
    entry = model.metadata_props.add()
    entry.key, entry.value = e.key, values.get(e.key, e.value)
  onnx.save(model, str(dst))


def test_what_export_writes_reads_back_equal(zero_policy):
  ckpt, policy = zero_policy
  contract = PolicyContract.of_checkpoint(ckpt)
  meta = PolicyMetadata.from_onnx(policy)
  assert meta == PolicyMetadata.of_contract(contract, ckpt)
  assert PolicyMetadata.from_json(json.loads(json.dumps(meta.to_json())), policy) == meta
  # The contract's facts, typed.
  assert (meta.stage, meta.robot, meta.robot_description) == ("pretrain", "g1", None)
  assert meta.control == ControlRate(control_dt=0.02, physics_dt=0.005, decimation=4)
  assert meta.observation_layout == contract.actor_obs_layout
  assert meta.action_joint_names == contract.action_joint_names
  assert meta.joint_names == tuple(contract.deployment["joint_names"])
  assert meta.switch is None and meta.clip_actions is None and meta.extra == {}


def test_an_entry_it_does_not_model_is_kept(zero_policy, tmp_path):
  _, policy = zero_policy
  model = onnx.load(str(policy))
  entry = model.metadata_props.add()
  entry.key, entry.value = "driver_note", json.dumps({"rev": 3})
  onnx.save(model, str(tmp_path / "noted.onnx"))
  meta = PolicyMetadata.from_onnx(tmp_path / "noted.onnx")
  assert meta.extra == {"driver_note": {"rev": 3}}
  assert meta.to_onnx_props()["driver_note"] == json.dumps({"rev": 3})


@pytest.mark.parametrize(
  "entry", ["control_dt", "joint_names", "observation_terms_clip", "switch", "faststair_robot"]
)
def test_a_missing_entry_names_the_file_and_the_entry(zero_policy, tmp_path, entry):
  _, policy = zero_policy
  _rewrite(policy, tmp_path / "short.onnx", drop=(entry,))
  with pytest.raises(ValueError, match=rf"short\.onnx: the field '{entry}' is missing"):
    PolicyMetadata.from_onnx(tmp_path / "short.onnx")


@pytest.mark.parametrize(
  ("entry", "value", "message"),
  [
    ("control_dt", '"fast"', r"control_dt must be a number, got 'fast'"),
    ("decimation", "4.0", r"decimation must be an integer >= 1, got 4.0"),
    ("default_joint_pos", "[0.0, 0.1]", r"default_joint_pos has 2 entries for 29 joint_names"),
    ("observation_terms_clip", "[[0, 1]]", r"observation_terms_clip has 1 entries for 8 obs"),
    ("switch", '{"vx": 0.8}', r"the field 'switch.obs_index' is missing"),
    ("joint_stiffness", "[1, 2", r"metadata joint_stiffness is not JSON"),
  ],
  ids=["type", "integer", "joint-count", "term-count", "nested", "not-json"],
)
def test_a_malformed_entry_names_the_file_and_the_entry(
  zero_policy, tmp_path, entry, value, message
):
  _, policy = zero_policy
  _rewrite(policy, tmp_path / "odd.onnx", **{entry: value})
  with pytest.raises(ValueError, match=r"odd\.onnx: " + message):
    PolicyMetadata.from_onnx(tmp_path / "odd.onnx")


def test_an_onnx_file_of_another_tool_is_named(zero_policy, tmp_path):
  _, policy = zero_policy
  model = onnx.load(str(policy))
  del model.metadata_props[:]
  onnx.save(model, str(tmp_path / "foreign.onnx"))
  with pytest.raises(ValueError, match=r"foreign\.onnx carries no FastStair metadata"):
    PolicyMetadata.from_onnx(tmp_path / "foreign.onnx")
