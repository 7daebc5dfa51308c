"""Checkpoint kinds: each stage directory carries a ``kind.json`` describing its checkpoints
(stage, robot, observation layout, network, deployment metadata), so that a stage given the
wrong kind of checkpoint refuses it before building anything."""

from __future__ import annotations

import json
from pathlib import Path

KIND_FILE = "kind.json"
FORMAT = "faststair-checkpoint/1"


def read_kind(checkpoint: Path) -> dict:
  """The kind of `checkpoint` (``model_<iter>.pt``), read from ``kind.json`` beside it."""
  checkpoint = Path(checkpoint)
  if not checkpoint.is_file():
    raise FileNotFoundError(f"checkpoint not found: {checkpoint}")
  kind_path = checkpoint.parent / KIND_FILE
  if not kind_path.is_file():
    raise ValueError(
      f"{checkpoint} is not a FastStair checkpoint: no {KIND_FILE} beside it "
      f"(expected {kind_path}, written by `faststair train`)"
    )
  kind = json.loads(kind_path.read_text())
  if kind.get("format") != FORMAT:
    raise ValueError(
      f"{kind_path}: unknown checkpoint format {kind.get('format')!r}, expected {FORMAT}"
    )
  return kind


def require_kind(checkpoint: Path, stage: str, robot: str, for_stage: str) -> dict:
  """`read_kind`, then insist on `stage` and `robot`; the error names what was given instead."""
  kind = read_kind(checkpoint)
  if kind["stage"] != stage:
    raise ValueError(
      f"`faststair train {for_stage}` needs a checkpoint of stage {stage!r} here, but "
      f"{checkpoint} is of stage {kind['stage']!r}"
    )
  if kind["robot"] != robot:
    raise ValueError(
      f"{checkpoint} was trained for robot {kind['robot']!r}, this run is for {robot!r}"
    )
  return kind


def require_control_dt(kind: dict, control_dt: float, source: Path | str) -> None:
  """Insist that a checkpoint's policy period (``deployment.control_dt``) is the task's: a
  policy trained at 50 Hz, fine-tuned, resumed or evaluated at 100 Hz would see another MDP
  (and a resume would switch its rollout length and discount mid-run)."""
  recorded = (kind.get("deployment") or {}).get("control_dt")
  if recorded is None:
    raise ValueError(f"{source}: its kind records no deployment.control_dt (an older format)")
  if abs(float(recorded) - control_dt) > 1e-9:
    raise ValueError(
      f"{source} was trained at a {recorded} s control period ({1 / float(recorded):g} Hz); "
      f"this robot's task runs at {control_dt} s ({1 / control_dt:g} Hz)"
    )


def load_checkpoint(checkpoint: Path, map_location: str = "cpu") -> dict:
  """``torch.load`` of an rsl_rl checkpoint, with an error that names the file if it is not one."""
  import pickle

  import torch

  try:
    state = torch.load(checkpoint, map_location=map_location, weights_only=False)
  except (pickle.UnpicklingError, RuntimeError, EOFError) as e:
    raise ValueError(
      f"{checkpoint} is not a readable torch checkpoint ({e.__class__.__name__})"
    ) from e
  if not isinstance(state, dict) or "actor_state_dict" not in state:
    raise ValueError(f"{checkpoint} holds no actor_state_dict: not an rsl_rl checkpoint")
  return state
