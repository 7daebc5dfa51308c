"""`faststair export CKPT --out policy.onnx`: the policy as one ONNX graph plus what a robot needs.

The graph maps the raw actor observation ``obs [1, D]`` to joint-position actions
``actions [1, A]`` (observation normalisation and, for the unified policy, both experts and
the v_x switch inside). The metadata carries the joint order, default pose, action scale, PD
gains, observation layout (term names, dims, scales) and control rate (``control_dt``,
``control_rate_hz``, ``decimation``: the robot's, 50 Hz for the G1, 100 Hz for Oli), from the
checkpoint's `PolicyContract` (``contract.json``): one `PolicyMetadata`, which its readers
(`faststair sim2sim`, `faststair bench policy`) read back with `PolicyMetadata.from_onnx`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tyro

from faststair.rl.contract import FORMAT as CONTRACT_FORMAT
from faststair.rl.contract import (
  ControlRate,
  DualExpertActor,
  PolicyContract,
  contract_path,
  load_policy,
)
from faststair.robots.spec import RobotDescription
from faststair.tasks.stages import StageSpec, recorded_stage
from faststair.utils.errors import FastStairInputError, InputFileNotFound
from faststair.utils.fields import FieldError, Fields, reading
from faststair.utils.io import atomic_path


@dataclass(kw_only=True)
class ExportArgs:
  """Export a FastStair checkpoint to ONNX with deployment metadata."""

  checkpoint: tyro.conf.Positional[Path]
  """The model_<iter>.pt to export (its contract.json must sit beside it)."""
  out: Path = Path("policy.onnx")
  """Output ONNX file."""
  robot: str | None = None
  """The robot the checkpoint must be for (g1, oli); default: whichever its contract names."""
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
    raise FastStairInputError(
      f"{checkpoint} was trained for robot {contract.robot!r}, --robot is {robot!r}"
    )
  if robot_description is not None:
    from faststair.robots import robot_spec

    spec = robot_spec(contract.robot, robot_description)
    contract = contract.with_robot_description(str(spec.description))
  # Before the export: a policy contract that lacks a deployment field is named, not half-written.
  meta = PolicyMetadata.of_contract(contract, checkpoint)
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
    for key, value in meta.to_onnx_props().items():
      entry = model.metadata_props.add()
      entry.key, entry.value = key, value
    onnx.save(model, str(tmp))
  print(f"wrote {out} ({contract.stage} policy, {contract.actor_obs_dim} -> {contract.action_dim})")
  return Path(out)


RAW_TEXT_KEYS = (
  "faststair_stage",
  "faststair_robot",
  "faststair_robot_description",
  "faststair_checkpoint",
  "faststair_contract",
)
"""Metadata kept as plain text in the ONNX file; every other entry is a JSON document."""


@dataclass(kw_only=True, frozen=True)
class ExpertSwitch:
  """A unified policy's switch: the high-speed expert acts where the observation's column
  `obs_index` (the commanded v_x) is above `vx` [m/s]."""

  obs_index: int
  vx: float

  def to_json(self) -> dict:
    return {"obs_index": self.obs_index, "vx": self.vx}


@dataclass(kw_only=True, frozen=True)
class PolicyMetadata:
  """An exported policy's ONNX metadata (``metadata_props``), as one type: what `faststair
  sim2sim`, `faststair bench policy` and a robot-side driver read. `export_policy` writes it
  from the checkpoint's `PolicyContract` (`of_contract`); `from_onnx` reads it back.

  Each field is one entry under its own key (the attribute's name; the identity's are
  ``faststair_<name>``), a JSON document except `RAW_TEXT_KEYS`. The file also carries
  ``control_rate_hz``, ``observation_dims`` and ``observation_names`` for a driver: they
  follow from `control` and `observation_layout` and are not read back. Joint lists are in
  `joint_names`' order, per-term lists in `observation_layout`'s."""

  stage: str
  """The policy's stage (``faststair_stage``; a version-1 export may carry a renamed one)."""
  robot: str
  """Robot name (``faststair_robot``)."""
  robot_description: str | None
  """The description it was trained on, for robots read from a path (Oli); None (an empty
  entry) otherwise (``faststair_robot_description``)."""
  checkpoint: str
  """The checkpoint it was exported from, resolved (``faststair_checkpoint``)."""
  contract_format: str
  """The `PolicyContract` format it was exported from (``faststair_contract``)."""
  control: ControlRate
  """``control_dt``, ``physics_dt`` and ``decimation``."""
  action_joint_names: tuple[str, ...]
  """The joints the actions drive, in action order."""
  action_scale: float | tuple[float, ...]
  """Joint target = default + scale * action; one value or one per action joint."""
  clip_actions: float | None
  """The actions' clip (None: unclipped)."""
  switch: ExpertSwitch | None
  """The unified policy's expert switch; None for a single MLP."""
  observation_layout: tuple[tuple[str, int], ...]
  """``((term, width), ...)`` of the actor observation, in order."""
  observation_terms_scale: tuple[float | tuple[float, ...], ...]
  observation_terms_clip: tuple[tuple[float, float], ...]
  """Each term's ``(low, high)`` clip, before its scale (``(-inf, inf)``: none)."""
  observation_terms_history_length: tuple[int, ...]
  observation_terms_flatten_history_dim: tuple[bool, ...]
  joint_names: tuple[str, ...]
  """The robot's actuated joints, in its model's order."""
  default_joint_pos: tuple[float, ...]
  joint_stiffness: tuple[float, ...]
  """PD gains (kp)."""
  joint_damping: tuple[float, ...]
  """PD gains (kd)."""
  joint_effort_limits: tuple[float | None, ...]
  """The actuators' force limits (None: unlimited)."""
  joint_velocity_limits: tuple[float | None, ...] | None
  """From the robot's description where it has them (Oli); None otherwise (the G1)."""
  command_names: tuple[str, ...]
  """The task's command terms."""
  run_path: str
  """mjlab's run identifier (the inits it started from, or ``local``)."""
  extra: Mapping[str, Any] = field(default_factory=dict)
  """Any other entry (a deployment field a newer mjlab adds), kept as the file has it."""

  @property
  def spec(self) -> StageSpec:
    """The policy's stage (a renamed one by today's name)."""
    return recorded_stage(self.stage)

  def __post_init__(self) -> None:
    terms = len(self.observation_layout)
    joints = len(self.joint_names)
    per = {
      "observation_terms_scale": (self.observation_terms_scale, terms, "observation terms"),
      "observation_terms_clip": (self.observation_terms_clip, terms, "observation terms"),
      "observation_terms_history_length": (
        self.observation_terms_history_length, terms, "observation terms"
      ),
      "observation_terms_flatten_history_dim": (
        self.observation_terms_flatten_history_dim, terms, "observation terms"
      ),
      "default_joint_pos": (self.default_joint_pos, joints, "joint_names"),
      "joint_stiffness": (self.joint_stiffness, joints, "joint_names"),
      "joint_damping": (self.joint_damping, joints, "joint_names"),
      "joint_effort_limits": (self.joint_effort_limits, joints, "joint_names"),
    }  # fmt: skip
    if self.joint_velocity_limits is not None:
      per["joint_velocity_limits"] = (self.joint_velocity_limits, joints, "joint_names")
    if isinstance(self.action_scale, tuple):
      per["action_scale"] = (self.action_scale, len(self.action_joint_names), "action joints")
    for name, (values, n, of) in per.items():
      if len(values) != n:
        raise FieldError(f"{name} has {len(values)} entries for {n} {of}")
    unknown = sorted(set(self.action_joint_names) - set(self.joint_names))
    if unknown:
      raise FieldError(f"action_joint_names {unknown} are not in joint_names")

  @property
  def observation_dims(self) -> tuple[int, ...]:
    return tuple(dim for _, dim in self.observation_layout)

  @property
  def observation_names(self) -> tuple[str, ...]:
    return tuple(name for name, _ in self.observation_layout)

  @classmethod
  def of_contract(cls, contract: PolicyContract, checkpoint: Path) -> PolicyMetadata:
    """The metadata of `checkpoint`'s export; `contract` is its policy contract. A deployment
    field it lacks is an error naming the contract's file."""
    source = contract_path(Path(checkpoint).parent)
    dep = Fields(dict(contract.deployment), "deployment")
    extra = {k: v for k, v in contract.deployment.items() if k not in _ENTRIES}
    switch = None
    if isinstance(contract.actor, DualExpertActor):
      switch = ExpertSwitch(obs_index=contract.actor.switch_obs_index, vx=contract.actor.switch_vx)
    with reading(source):
      return cls(
        stage=contract.stage,
        robot=contract.robot,
        robot_description=contract.robot_description,
        checkpoint=str(Path(checkpoint).resolve()),
        contract_format=CONTRACT_FORMAT,
        control=contract.control,
        action_joint_names=tuple(contract.action_joint_names),
        clip_actions=contract.clip_actions,
        switch=switch,
        observation_layout=tuple(contract.actor_obs_layout),
        **_deployment_fields(dep),
        extra=extra,
      )

  # --- the file ----------------------------------------------------------------------------
  def to_json(self) -> dict[str, Any]:
    """Every entry, decoded: {key: JSON value} (`RAW_TEXT_KEYS`' values are strings)."""
    return {
      **self.extra,
      "run_path": self.run_path,
      "joint_names": list(self.joint_names),
      "joint_stiffness": list(self.joint_stiffness),
      "joint_damping": list(self.joint_damping),
      "default_joint_pos": list(self.default_joint_pos),
      "command_names": list(self.command_names),
      "observation_names": list(self.observation_names),
      "observation_terms_scale": [
        list(s) if isinstance(s, tuple) else s for s in self.observation_terms_scale
      ],
      "observation_terms_flatten_history_dim": list(self.observation_terms_flatten_history_dim),
      "observation_terms_history_length": list(self.observation_terms_history_length),
      "observation_terms_clip": [list(c) for c in self.observation_terms_clip],
      "action_scale": (
        list(self.action_scale) if isinstance(self.action_scale, tuple) else self.action_scale
      ),
      "joint_effort_limits": list(self.joint_effort_limits),
      "joint_velocity_limits": (
        None if self.joint_velocity_limits is None else list(self.joint_velocity_limits)
      ),
      "action_joint_names": list(self.action_joint_names),
      "observation_dims": list(self.observation_dims),
      "control_dt": self.control.control_dt,
      "physics_dt": self.control.physics_dt,
      "decimation": self.control.decimation,
      "clip_actions": self.clip_actions,
      "control_rate_hz": round(self.control.hz, 1),
      "observation_layout": [[name, dim] for name, dim in self.observation_layout],
      "switch": None if self.switch is None else self.switch.to_json(),
      "faststair_stage": self.stage,
      "faststair_robot": self.robot,
      "faststair_robot_description": self.robot_description or "",
      "faststair_checkpoint": self.checkpoint,
      "faststair_contract": self.contract_format,
    }

  @classmethod
  def from_json(cls, d: Any, source: Path | str = "policy.onnx") -> PolicyMetadata:
    """The metadata in `d` ({key: decoded entry}, `to_json`'s form). A missing or malformed
    entry is an error naming `source` and the entry."""
    with reading(source):
      f = Fields(d, "")
      switch = f.raw("switch")
      if switch is not None:
        s = f.obj("switch")
        switch = ExpertSwitch(obs_index=s.integer("obs_index", minimum=0), vx=s.number("vx"))
      layout = f.raw("observation_layout")
      if not isinstance(layout, list) or not all(
        isinstance(t, list) and len(t) == 2 and isinstance(t[0], str) and t[0]
        and isinstance(t[1], int) and not isinstance(t[1], bool) and t[1] >= 1
        for t in layout
      ):  # fmt: skip
        raise FieldError(f"observation_layout must be a list of [term, width], got {layout!r}")
      description = f.text("faststair_robot_description", empty=True)
      return cls(
        stage=f.text("faststair_stage"),
        robot=f.text("faststair_robot"),
        robot_description=description or None,
        checkpoint=f.text("faststair_checkpoint"),
        contract_format=f.text("faststair_contract"),
        control=ControlRate(
          control_dt=f.number("control_dt"),
          physics_dt=f.number("physics_dt"),
          decimation=f.integer("decimation", minimum=1),
        ),
        action_joint_names=f.texts("action_joint_names"),
        clip_actions=f.number_or_none("clip_actions"),
        switch=switch,
        observation_layout=tuple((name, dim) for name, dim in layout),
        **_deployment_fields(f),
        extra={k: v for k, v in d.items() if k not in _ENTRIES},
      )

  def to_onnx_props(self) -> dict[str, str]:
    """The ONNX ``metadata_props``: each entry as JSON text, `RAW_TEXT_KEYS` as they are."""
    return {k: v if k in RAW_TEXT_KEYS else json.dumps(v) for k, v in self.to_json().items()}

  @classmethod
  def from_onnx(cls, onnx_path: Path) -> PolicyMetadata:
    """The metadata of an exported policy. A missing file, a torch checkpoint given for it, a
    damaged or foreign file, and a missing or malformed entry are errors naming it."""
    import onnx

    onnx_path = Path(onnx_path)
    if not onnx_path.is_file():
      raise InputFileNotFound(f"policy not found: {onnx_path}")
    with onnx_path.open("rb") as f:
      head = f.read(4)
    if head[:2] == b"PK" or onnx_path.suffix == ".pt":
      raise FastStairInputError(
        f"{onnx_path} is a torch checkpoint, not an ONNX policy: run `faststair export "
        f"{onnx_path} --out policy.onnx` first"
      )
    try:
      model = onnx.load(str(onnx_path))
    except Exception as e:  # protobuf's DecodeError and friends: a damaged or foreign file
      raise FastStairInputError(
        f"{onnx_path} is not a readable ONNX file (damaged, truncated or another format: "
        f"{e.__class__.__name__})"
      ) from None
    if not model.graph.node:
      raise FastStairInputError(
        f"{onnx_path} holds no ONNX graph (damaged, truncated or another format)"
      )
    entries: dict[str, Any] = {}
    for entry in model.metadata_props:
      if entry.key in RAW_TEXT_KEYS:
        entries[entry.key] = entry.value
        continue
      try:
        entries[entry.key] = json.loads(entry.value)
      except json.JSONDecodeError:
        if entry.key in _ENTRIES:
          raise FastStairInputError(
            f"{onnx_path}: metadata {entry.key} is not JSON ({entry.value[:80]!r})"
          ) from None
        entries[entry.key] = entry.value  # another tool's entry: kept as text
    if "faststair_contract" not in entries:
      raise FastStairInputError(
        f"{onnx_path} carries no FastStair metadata (no faststair_contract entry): export the "
        "policy with `faststair export`"
      )
    return cls.from_json(entries, onnx_path)


_DERIVED = frozenset({"control_rate_hz", "observation_dims", "observation_names"})
"""Entries written for a driver that follow from others (not read back)."""
_ENTRIES = _DERIVED | {
  "run_path", "joint_names", "joint_stiffness", "joint_damping", "default_joint_pos",
  "command_names", "observation_terms_scale", "observation_terms_flatten_history_dim",
  "observation_terms_history_length", "observation_terms_clip", "action_scale",
  "joint_effort_limits", "joint_velocity_limits", "action_joint_names", "control_dt",
  "physics_dt", "decimation", "clip_actions", "observation_layout", "switch", *RAW_TEXT_KEYS,
}  # fmt: skip
"""Every entry `PolicyMetadata` writes; any other is its `extra`."""


def _deployment_fields(f: Fields) -> dict[str, Any]:
  """mjlab's deployment entries (and FastStair's joint limits), typed."""
  scales = f.elements("observation_terms_scale")
  clips = f.elements("observation_terms_clip")
  action_scale = (
    f.numbers("action_scale") if isinstance(f.raw("action_scale"), list)
    else f.number("action_scale")
  )  # fmt: skip
  velocity = f.raw("joint_velocity_limits")
  return {
    "run_path": f.text("run_path", empty=True),
    "joint_names": f.texts("joint_names"),
    "default_joint_pos": f.numbers("default_joint_pos"),
    "joint_stiffness": f.numbers("joint_stiffness"),
    "joint_damping": f.numbers("joint_damping"),
    "joint_effort_limits": f.numbers("joint_effort_limits", none=True),
    "joint_velocity_limits": (
      None if velocity is None else f.numbers("joint_velocity_limits", none=True)
    ),
    "command_names": f.texts("command_names"),
    "action_scale": action_scale,
    "observation_terms_scale": tuple(
      scales.numbers(k) if isinstance(scales.raw(k), list) else scales.number(k)
      for k in scales.keys()
    ),
    "observation_terms_clip": tuple(clips.numbers(k, length=2) for k in clips.keys()),
    "observation_terms_history_length": f.integers("observation_terms_history_length", minimum=0),
    "observation_terms_flatten_history_dim": f.flags("observation_terms_flatten_history_dim"),
  }
