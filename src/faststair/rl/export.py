"""`faststair export CKPT --out policy.onnx`: the policy as one ONNX graph plus what a robot needs.

The graph maps the raw actor observation ``obs [1, D]`` to joint-position actions
``actions [1, A]`` (observation normalisation and, for the unified policy, both experts and
the v_x switch inside). The metadata carries the joint order, default pose, action scale, PD
gains, observation layout (term names, dims, scales) and control rate (``control_dt``,
``control_rate_hz``, ``decimation``: the robot's, 50 Hz for the G1, 100 Hz for Oli), from the
checkpoint's `PolicyContract` (``kind.json``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import tyro

from faststair.rl.contract import load_policy
from faststair.robots.spec import RobotDescription
from faststair.utils.io import atomic_path


@dataclass(kw_only=True)
class ExportArgs:
  """Export a FastStair checkpoint to ONNX with deployment metadata."""

  checkpoint: tyro.conf.Positional[Path]
  """The model_<iter>.pt to export (kind.json must sit beside it)."""
  out: Path = Path("policy.onnx")
  """Output ONNX file."""
  robot: str | None = None
  """The robot the checkpoint must be for (g1, oli); default: whichever its kind.json names."""
  robot_description: RobotDescription = None

  def run(self) -> Path:
    return export_policy(self.checkpoint, self.out, self.robot, self.robot_description)


def export_policy(
  checkpoint: Path,
  out: Path,
  robot: str | None = None,
  robot_description: Path | None = None,
) -> Path:
  """Write `checkpoint`'s actor to `out`. `robot`, when given, must be the checkpoint's;
  `robot_description` replaces the description path recorded at training (a moved copy), and
  is checked the way training checks it."""
  import onnx
  import torch

  from faststair.utils.checks import output_file

  output_file("--out", out)
  actor, contract = load_policy(checkpoint)
  if robot is not None and robot != contract.robot:
    raise ValueError(f"{checkpoint} was trained for robot {contract.robot!r}, --robot is {robot!r}")
  if robot_description is not None:
    from faststair.robots import robot_spec

    spec = robot_spec(contract.robot, robot_description)
    contract = contract.with_robot_description(str(spec.description))
  net = actor.as_onnx(verbose=False).eval()
  with atomic_path(Path(out)) as tmp:
    torch.onnx.export(
      net,
      net.get_dummy_inputs(),
      str(tmp),
      input_names=["obs"],
      output_names=["actions"],
      opset_version=18,
      dynamo=False,
      dynamic_axes={},
    )
    model = onnx.load(str(tmp))
    for key, value in contract.onnx_metadata(checkpoint).items():
      entry = model.metadata_props.add()
      entry.key, entry.value = key, value
    onnx.save(model, str(tmp))
  print(f"wrote {out} ({contract.stage} policy, {contract.actor_obs_dim} -> {contract.action_dim})")
  return Path(out)


def read_metadata(onnx_path: Path) -> dict:
  """The metadata of an exported policy, JSON fields decoded."""
  import onnx

  onnx_path = Path(onnx_path)
  if not onnx_path.is_file():
    raise FileNotFoundError(f"policy not found: {onnx_path}")
  with onnx_path.open("rb") as f:
    head = f.read(4)
  if head[:2] == b"PK" or onnx_path.suffix == ".pt":
    raise ValueError(
      f"{onnx_path} is a torch checkpoint, not an ONNX policy: run `faststair export "
      f"{onnx_path} --out policy.onnx` first"
    )
  try:
    model = onnx.load(str(onnx_path))
  except Exception as e:  # protobuf's DecodeError and friends: a damaged or foreign file
    raise ValueError(
      f"{onnx_path} is not a readable ONNX file (damaged, truncated or another format: "
      f"{e.__class__.__name__})"
    ) from None
  if not model.graph.node:
    raise ValueError(f"{onnx_path} holds no ONNX graph (damaged, truncated or another format)")
  out = {}
  for entry in model.metadata_props:
    try:
      out[entry.key] = json.loads(entry.value)
    except json.JSONDecodeError:
      out[entry.key] = entry.value
  return out
