"""`faststair export CKPT --out policy.onnx`: the policy as one ONNX graph plus what a robot needs.

The graph maps the raw actor observation ``obs [1, D]`` to joint-position actions
``actions [1, A]`` (observation normalisation and, for the unified policy, both experts and
the v_x switch inside). The metadata carries the joint order, default pose, action scale, PD
gains, observation layout (term names, dims, scales) and control rate (``control_dt``,
``control_rate_hz``, ``decimation``: the robot's, 50 Hz for the G1, 100 Hz for Oli), from the
checkpoint's ``kind.json``.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path

import torch
import tyro
from tensordict import TensorDict

from faststair.rl.checkpoints import load_checkpoint, read_kind, require_weights_match
from faststair.robots.spec import RobotDescription
from faststair.utils.io import atomic_path

_DIST = {"class_name": "GaussianDistribution", "init_std": 1.0, "std_type": "scalar"}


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


def build_actor(kind: dict) -> torch.nn.Module:
  """An empty actor of the checkpoint's kind (an rsl_rl model), ready for its state dict."""
  from rsl_rl.models import MLPModel

  from faststair.rl.lora import DualExpertModel

  obs = TensorDict({"actor": torch.zeros(1, kind["actor_obs_dim"])}, batch_size=[1])
  groups = {"actor": ["actor"], "critic": ["actor"]}
  args = (
    obs,
    groups,
    "actor",
    kind["action_dim"],
    kind["actor_hidden_dims"],
    "elu",
    True,
    copy.deepcopy(_DIST),
  )
  if kind["actor_class"] == "dual-expert":
    return DualExpertModel(
      *args,
      switch_index=kind["switch"]["obs_index"],
      switch_vx=kind["switch"]["vx"],
      lora_rank=kind["lora"]["rank"],
      lora_alpha=kind["lora"]["alpha"],
    )
  if kind["actor_class"] == "mlp":
    return MLPModel(*args)
  raise ValueError(f"unknown actor class {kind['actor_class']!r} in kind.json")


def load_actor(checkpoint: Path) -> tuple[torch.nn.Module, dict]:
  kind = read_kind(checkpoint)
  state = load_checkpoint(checkpoint)
  require_weights_match(state, kind, checkpoint)
  actor = build_actor(kind)
  actor.load_state_dict(state["actor_state_dict"])
  return actor.eval(), kind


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

  from faststair.utils.checks import output_file

  output_file("--out", out)
  actor, kind = load_actor(checkpoint)
  if robot is not None and robot != kind["robot"]:
    raise ValueError(f"{checkpoint} was trained for robot {kind['robot']!r}, --robot is {robot!r}")
  if robot_description is not None:
    from faststair.robots import robot_spec

    spec = robot_spec(kind["robot"], robot_description)
    kind = {**kind, "robot_description": str(spec.description)}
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
    for key, value in onnx_metadata(kind, checkpoint).items():
      entry = model.metadata_props.add()
      entry.key, entry.value = key, value
    onnx.save(model, str(tmp))
  print(f"wrote {out} ({kind['stage']} policy, {kind['actor_obs_dim']} -> {kind['action_dim']})")
  return Path(out)


def onnx_metadata(kind: dict, checkpoint: Path) -> dict[str, str]:
  """String metadata: every deployment field as JSON, plus the policy's identity."""
  deployment = dict(kind["deployment"])
  if "physics_dt" in deployment:
    from faststair.robots.spec import control_decimation

    # A kind.json of another version or written by hand: the period must still be a whole
    # number of physics steps, and the decimation the one it implies.
    n = control_decimation(deployment["control_dt"], deployment["physics_dt"])
    if deployment.setdefault("decimation", n) != n:
      raise ValueError(
        f"{checkpoint}: kind.json says decimation {deployment['decimation']}, its control_dt "
        f"{deployment['control_dt']} s at {deployment['physics_dt']} s physics steps is {n}"
      )
  meta = {k: json.dumps(v) for k, v in deployment.items()}
  meta.update(
    faststair_stage=kind["stage"],
    faststair_robot=kind["robot"],
    faststair_robot_description=kind.get("robot_description") or "",
    faststair_checkpoint=str(Path(checkpoint).resolve()),
    control_rate_hz=f"{1.0 / deployment['control_dt']:.1f}",
    observation_layout=json.dumps(
      list(zip(kind["actor_obs_terms"], kind["deployment"]["observation_dims"], strict=True))
    ),
    switch=json.dumps(kind["switch"]),
  )
  return meta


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
