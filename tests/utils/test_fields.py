"""`faststair.utils.fields`: a malformed file is one user error naming the file and the field;
a bug inside a reader keeps its own exception and traceback."""

import json

import pytest

from faststair.utils.errors import FastStairInputError
from faststair.utils.fields import Fields, reading


def test_reading_names_the_source_and_the_field():
  with pytest.raises(FastStairInputError, match=r"^run/x.json: a.b must be a number, got 'z'$"):
    with reading("run/x.json"):
      Fields({"a": {"b": "z"}}).obj("a").number("b")
  with pytest.raises(FastStairInputError, match=r"^x.json: the field 'c' is missing$"):
    with reading("x.json"):
      Fields({}).raw("c")


def test_reading_keeps_the_kind_of_input_error():
  """A missing file named inside a reader stays a `FileNotFoundError` (``except
  FileNotFoundError`` still sees it), with the source in front."""
  from faststair.utils.errors import InputFileNotFound

  with pytest.raises(FileNotFoundError, match=r"^run/x.json: checkpoint not found: a.pt$") as e:
    with reading("run/x.json"):
      raise InputFileNotFound("checkpoint not found: a.pt")
  assert type(e.value) is InputFileNotFound


@pytest.mark.parametrize("bug", [ValueError("a reader's bug"), KeyError("k"), TypeError("t")])
def test_a_bug_inside_a_reader_keeps_its_exception(bug):
  def reader():
    with reading("x.json"):
      raise bug

  with pytest.raises(type(bug)) as e:
    reader()
  assert e.value is bug and not isinstance(e.value, FastStairInputError)  # not wrapped


def test_the_contract_reader_keeps_a_bugs_traceback(monkeypatch, tmp_path):
  """`PolicyContract.from_json` reads through `Fields` and `reading`: its malformed fields are
  user errors (tests/rl/test_contract.py), a bug in one of its readers is not."""
  from faststair.rl.contract import FORMAT, MlpActor, PolicyContract

  minimal = {
    "format": FORMAT, "stage": "pretrain", "robot": "g1", "robot_description": None,
    "actor": {"type": "mlp", "hidden_dims": [8]}, "critic": {"hidden_dims": [8]},
    "activation": "elu", "obs_normalization": True, "distribution": {},
    "observations": {"actor": {"terms": ["a"], "dims": [3]}, "critic_dim": 4},
    "actions": {"dim": 1, "joint_names": ["j"]},
    "control": {"control_dt": 0.02, "physics_dt": 0.005, "decimation": 4},
    "engine": "mujoco", "clip_actions": None, "init_from": {}, "deployment": {},
  }  # fmt: skip
  path = tmp_path / "contract.json"
  path.write_text(json.dumps(minimal))
  assert PolicyContract.read(path).actor == MlpActor(hidden_dims=(8,))

  def broken(cls, f):
    return {}["hidden_dims"]  # a reader's bug: a KeyError of its own

  monkeypatch.setattr(MlpActor, "from_json", classmethod(broken))
  with pytest.raises(KeyError, match="hidden_dims") as e:
    PolicyContract.read(path)
  assert not isinstance(e.value, FastStairInputError)
  monkeypatch.undo()
  # The types' own checks of the file's values are input errors, named with the file.
  odd = {**minimal, "control": {"control_dt": 0.02, "physics_dt": 0.005, "decimation": 3}}
  with pytest.raises(FastStairInputError, match=r"^c.json: decimation 3 does not match"):
    PolicyContract.from_json(odd, "c.json")
