"""`RunRecord`, FastStair's entry in a checkpoint's infos: written and read back equal, a
missing or malformed field named with the file, never filled in."""

import pytest
import torch

from faststair.rl.checkpoints import INFOS_KEY, RunRecord, compact_state

RECORD = RunRecord(
  learning_rate=3.9e-5,
  env_steps=1_794_048,
  train_s=4115.4,
  form="full",
  terrain_levels=torch.tensor([0, 3, 9], dtype=torch.int16),
  terrain_types=torch.tensor([1, 0, 1], dtype=torch.int16),
)


def _state(entry) -> dict:
  return {"actor_state_dict": {}, "critic_state_dict": {}, "iter": 7, "infos": {INFOS_KEY: entry}}


def test_the_record_round_trips_through_a_checkpoints_infos():
  back = RunRecord.of(_state(RECORD.to_infos()), "model_7.pt")
  assert (back.learning_rate, back.env_steps, back.train_s, back.form) == (
    3.9e-5, 1_794_048, 4115.4, "full"
  )  # fmt: skip
  assert torch.equal(back.terrain_levels, RECORD.terrain_levels)
  assert torch.equal(back.terrain_types, RECORD.terrain_types)
  # rsl_rl's and mjlab's own checkpoints carry none: their counters are unknown, not 0.
  assert RunRecord.of({"infos": {"env_state": {}}}, "theirs.pt") is None


@pytest.mark.parametrize("field", ["learning_rate", "env_steps", "train_s", "form"])
def test_a_missing_field_is_named_with_the_file(field):
  entry = RECORD.to_infos()
  del entry[field]
  with pytest.raises(ValueError, match=rf"model_7.pt: infos.faststair has no '{field}'"):
    RunRecord.of(_state(entry), "runs/x/model_7.pt")


def test_malformed_entries_are_named():
  with pytest.raises(ValueError, match=r"form is 'tiny', not one of \['full', 'compact'\]"):
    RunRecord.of(_state({**RECORD.to_infos(), "form": "tiny"}), "m.pt")
  half = RECORD.to_infos()
  del half["terrain_types"]
  with pytest.raises(ValueError, match="only one of terrain_levels and terrain_types"):
    RunRecord.of(_state(half), "m.pt")
  with pytest.raises(ValueError, match="is not a mapping"):
    RunRecord.of(_state([1, 2]), "m.pt")


def test_the_compact_form_keeps_the_record_and_takes_the_optimisers_rate():
  full = _state(RECORD.to_infos())
  full["optimizer_state_dict"] = {"param_groups": [{"lr": 2e-4}]}
  compact = compact_state(full, "model_7.pt")
  record = RunRecord.of(compact, "model_7.pt")
  assert "optimizer_state_dict" not in compact and record.form == "compact"
  assert record.learning_rate == 2e-4 and record.env_steps == RECORD.env_steps
  with pytest.raises(ValueError, match="model_9.pt: records no learning rate"):
    compact_state({"actor_state_dict": {}, "critic_state_dict": {}, "iter": 9}, "model_9.pt")
