"""The stage -> policy -> deployment contract: what a stage's checkpoints are, as one type.

`faststair train` writes one `PolicyContract` per stage directory (``contract.json``, beside the
``model_<iter>.pt`` files); export, eval, sim2sim (through the ONNX metadata export writes
from it, `faststair.rl.export.PolicyMetadata`), bench and viz only read it. It names the stage
and robot, the actor's architecture (`MlpActor` or the stage-3 `DualExpertActor`), the
critic, the observation and action layout, the control rate and the deployment metadata, and
it builds what it describes: the empty actor (`build_actor`) and the PPO runner config
(`runner_cfg`). Nothing else parses ``contract.json``.

Versions: ``faststair-policy/2`` (this one). Stage directories written before it
(``faststair-checkpoint/1``) are migrated on reading (`_from_v1`: the same facts under other
keys); any other format is a `FastStairInputError` naming the file. The file was called
``kind.json`` until it was renamed: a stage directory holding only that is read the same
(`contract_path`), and the next `PolicyContract.write` there replaces it with ``contract.json``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from faststair.engines import ENGINE_NAMES, EngineName
from faststair.tasks.names import ACTOR_GROUP, CRITIC_GROUP, JOINT_POS_ACTION
from faststair.tasks.stages import (
  LORA_ALPHA,
  LORA_RANK,
  LORA_SWITCH_VX,
  Stage,
  StageSpec,
  stage_spec,
)
from faststair.utils.errors import FastStairInputError, InputFileNotFound
from faststair.utils.fields import FieldError, Fields, reading

if TYPE_CHECKING:
  import torch
  from mjlab.rl import RslRlOnPolicyRunnerCfg

  from faststair.robots import RobotSpec

CONTRACT_FILE = "contract.json"
"""The policy contract's file name in a stage directory (what `PolicyContract.write` writes)."""
LEGACY_CONTRACT_FILE = "kind.json"
"""Its earlier name (version 1, and version 2 before the rename): read where no
`CONTRACT_FILE` is (runs committed and started before), never written."""
FORMAT = "faststair-policy/2"
LEGACY_FORMAT = "faststair-checkpoint/1"


def _dims(f: Fields, key: str) -> tuple[int, ...]:
  """A non-empty list of layer or observation widths (integers >= 1)."""
  dims = f.integers(key, minimum=1)
  if not dims:
    raise FieldError(f"{f.name(key)} must be a non-empty list of integers >= 1, got []")
  return dims


@dataclass(kw_only=True, frozen=True)
class MlpActor:
  """One MLP (rsl_rl's ``MLPModel``): stage 1, the experts, the baselines."""

  TAG: ClassVar[str] = "mlp"
  hidden_dims: tuple[int, ...]

  def model_kwargs(self) -> dict:
    return {}

  def to_json(self) -> dict:
    return {"type": self.TAG, "hidden_dims": list(self.hidden_dims)}

  @classmethod
  def from_json(cls, f: Fields) -> MlpActor:
    return cls(hidden_dims=_dims(f, "hidden_dims"))


@dataclass(kw_only=True, frozen=True)
class DualExpertActor:
  """Both experts behind the v_x rule switch, LoRA adapters on every linear layer (stage 3,
  paper Sec. III-B-6; `faststair.rl.lora.DualExpertModel`)."""

  TAG: ClassVar[str] = "dual-expert"
  hidden_dims: tuple[int, ...]
  """Each expert branch's hidden layers (the experts' own)."""
  switch_obs_index: int = 0
  """Column of the raw actor observation holding the commanded v_x."""
  switch_vx: float = LORA_SWITCH_VX
  """The high-speed branch acts where v_x > switch_vx [m/s]."""
  lora_rank: int = LORA_RANK
  lora_alpha: float = LORA_ALPHA

  def model_kwargs(self) -> dict:
    return {
      "switch_index": self.switch_obs_index,
      "switch_vx": self.switch_vx,
      "lora_rank": self.lora_rank,
      "lora_alpha": self.lora_alpha,
    }

  def to_json(self) -> dict:
    return {
      "type": self.TAG,
      "hidden_dims": list(self.hidden_dims),
      "switch": {"obs_index": self.switch_obs_index, "vx": self.switch_vx},
      "lora": {"rank": self.lora_rank, "alpha": self.lora_alpha},
    }

  @classmethod
  def from_json(cls, f: Fields) -> DualExpertActor:
    switch, lora = f.obj("switch"), f.obj("lora")
    return cls(
      hidden_dims=_dims(f, "hidden_dims"),
      switch_obs_index=switch.integer("obs_index", minimum=0),
      switch_vx=switch.number("vx"),
      lora_rank=lora.integer("rank", minimum=1),
      lora_alpha=lora.number("alpha"),
    )


ActorSpec = MlpActor | DualExpertActor
_ACTORS: dict[str, type[MlpActor] | type[DualExpertActor]] = {
  cls.TAG: cls for cls in (MlpActor, DualExpertActor)
}


@dataclass(kw_only=True, frozen=True)
class ControlRate:
  """The policy period and how it is made of physics steps."""

  control_dt: float
  """Policy period [s] (the robot's: 0.02 for the G1, 0.01 for Oli)."""
  physics_dt: float
  """Physics step [s]."""
  decimation: int
  """Physics steps per policy step, control_dt / physics_dt (a whole number)."""

  def __post_init__(self) -> None:
    if not (0 < self.control_dt < math.inf and 0 < self.physics_dt < math.inf):
      raise FieldError(f"control_dt and physics_dt must be finite and > 0, got {self}")
    from faststair.robots.spec import control_decimation

    n = control_decimation(self.control_dt, self.physics_dt)  # a whole number, or an error
    if n != self.decimation:
      raise FieldError(
        f"decimation {self.decimation} does not match control_dt {self.control_dt} s at "
        f"{self.physics_dt} s physics steps ({n})"
      )

  @property
  def hz(self) -> float:
    return 1.0 / self.control_dt


@dataclass(kw_only=True, frozen=True)
class PolicyContract:
  """What a stage's checkpoints are, and what deploying them needs (``contract.json``)."""

  stage: Stage
  robot: str
  """Robot name (``--robot``)."""
  robot_description: str | None = None
  """The description directory it was trained on, for robots read from a path (Oli)."""
  actor: ActorSpec
  critic_hidden_dims: tuple[int, ...]
  activation: str
  """Hidden-layer activation of both networks (rsl_rl's name: ``elu``)."""
  obs_normalization: bool
  """Both networks normalise their observations (rsl_rl's running mean and variance)."""
  distribution: Mapping[str, Any]
  """The actor's action distribution (rsl_rl ``distribution_cfg``)."""
  actor_obs_terms: tuple[str, ...]
  """The actor observation's terms, in order (names of the task's ``actor`` group)."""
  actor_obs_dims: tuple[int, ...]
  """Each term's width; the observation is their concatenation."""
  critic_obs_dim: int
  action_dim: int
  action_joint_names: tuple[str, ...]
  """The joints the actions drive, in action order."""
  control: ControlRate
  engine: EngineName = "mjlab"
  """The engine it was trained on (mjlab: MuJoCo Warp; mujoco: MuJoCo C). Either engine loads,
  evaluates and exports it: the task, its observations and its physics are the same."""
  clip_actions: float | None = None
  """rsl_rl's action clip (None: unclipped)."""
  init_from: Mapping[str, str] = field(default_factory=dict)
  """Stage -> checkpoint this stage started from."""
  deployment: Mapping[str, Any] = field(default_factory=dict)
  """mjlab's export metadata (joint order, default pose, PD gains, action scale, observation
  scales and clips) and the joints' effort and velocity limits: what a robot-side driver
  needs beyond the fields above."""

  def __post_init__(self) -> None:
    spec = self.spec  # an unknown stage is named here
    if len(self.actor_obs_terms) != len(self.actor_obs_dims):
      raise FieldError(
        f"{len(self.actor_obs_terms)} observation terms but {len(self.actor_obs_dims)} widths"
      )
    if len(self.action_joint_names) != self.action_dim:
      raise FieldError(
        f"action_dim {self.action_dim} but {len(self.action_joint_names)} action joints"
      )
    if spec.fuses_experts != isinstance(self.actor, DualExpertActor):
      raise FieldError(f"stage {self.stage!r} cannot have a {self.actor.TAG} actor")

  @property
  def spec(self) -> StageSpec:
    """The stage's spec (resolved from `stage`, which the file records: a renamed stage is
    migrated to today's name on reading)."""
    return stage_spec(self.stage)

  @property
  def actor_obs_dim(self) -> int:
    return sum(self.actor_obs_dims)

  @property
  def actor_obs_layout(self) -> tuple[tuple[str, int], ...]:
    """``((term, width), ...)`` of the actor observation, in order."""
    return tuple(zip(self.actor_obs_terms, self.actor_obs_dims, strict=True))

  # --- the file ----------------------------------------------------------------------------
  def to_json(self) -> dict:
    return {
      "format": FORMAT,
      "stage": self.stage,
      "robot": self.robot,
      "robot_description": self.robot_description,
      "actor": self.actor.to_json(),
      "critic": {"hidden_dims": list(self.critic_hidden_dims)},
      "activation": self.activation,
      "obs_normalization": self.obs_normalization,
      "distribution": dict(self.distribution),
      "observations": {
        "actor": {"terms": list(self.actor_obs_terms), "dims": list(self.actor_obs_dims)},
        "critic_dim": self.critic_obs_dim,
      },
      "actions": {"dim": self.action_dim, "joint_names": list(self.action_joint_names)},
      "control": dataclasses.asdict(self.control),
      "engine": self.engine,
      "clip_actions": self.clip_actions,
      "init_from": dict(self.init_from),
      "deployment": dict(self.deployment),
    }

  @classmethod
  def from_json(cls, d: Any, source: Path | str = CONTRACT_FILE) -> PolicyContract:
    """The contract in `d` (a parsed ``contract.json``); a version-1 one is migrated. Anything
    else (another format, a missing or malformed field) is a `FastStairInputError` naming
    `source`."""
    if not isinstance(d, dict):
      raise FastStairInputError(f"{source} holds a JSON {type(d).__name__}, not a policy contract")
    fmt = d.get("format")
    if fmt not in (FORMAT, LEGACY_FORMAT):
      raise FastStairInputError(
        f"{source}: unknown checkpoint format {fmt!r}, expected {FORMAT} (or {LEGACY_FORMAT})"
      )
    with reading(source):
      if fmt == LEGACY_FORMAT:
        d = _from_v1(d)
      f = Fields(d)
      actor = f.obj("actor")
      obs, control, actions = f.obj("observations"), f.obj("control"), f.obj("actions")
      obs_actor, init_from = obs.obj("actor"), f.obj("init_from")
      return cls(
        stage=f.text("stage"),
        robot=f.text("robot"),
        robot_description=f.text_or_none("robot_description"),
        actor=_ACTORS[actor.choice("type", tuple(_ACTORS))].from_json(actor),
        critic_hidden_dims=_dims(f.obj("critic"), "hidden_dims"),
        activation=f.text("activation"),
        obs_normalization=f.flag("obs_normalization"),
        distribution=dict(f.obj("distribution").d),
        actor_obs_terms=obs_actor.texts("terms"),
        actor_obs_dims=_dims(obs_actor, "dims"),
        critic_obs_dim=obs.integer("critic_dim", minimum=1),
        action_dim=actions.integer("dim", minimum=1),
        action_joint_names=actions.texts("joint_names"),
        control=ControlRate(
          control_dt=control.number("control_dt"),
          physics_dt=control.number("physics_dt"),
          decimation=control.integer("decimation", minimum=1),
        ),
        engine=f.choice("engine", ENGINE_NAMES),
        clip_actions=f.number_or_none("clip_actions"),
        init_from={k: init_from.text(k) for k in init_from.keys()},
        deployment=dict(f.obj("deployment").d),
      )

  def write(self, stage_dir: Path) -> Path:
    """Write ``stage_dir/contract.json`` atomically and remove a legacy ``kind.json`` there
    (one contract per stage directory, under its one name); returns its path."""
    from faststair.utils.io import write_json_atomic

    path = Path(stage_dir) / CONTRACT_FILE
    write_json_atomic(path, self.to_json())
    (path.parent / LEGACY_CONTRACT_FILE).unlink(missing_ok=True)
    return path

  @classmethod
  def read(cls, path: Path) -> PolicyContract:
    """The contract in a ``contract.json`` file (a stage directory: its `contract_path`; a
    ``contract.json`` that is not there: the legacy ``kind.json`` beside it, if that is)."""
    path = Path(path)
    if path.is_dir():
      path = contract_path(path)
    elif path.name == CONTRACT_FILE and not path.exists():
      path = contract_path(path.parent)
    if not path.is_file():
      raise InputFileNotFound(f"no policy contract at {path}")
    try:
      d = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
      raise FastStairInputError(f"{path} is not valid JSON ({e})") from None
    return cls.from_json(d, path)

  @classmethod
  def of_checkpoint(cls, checkpoint: Path) -> PolicyContract:
    """The contract of `checkpoint` (``model_<iter>.pt``), from the ``contract.json`` (or a
    legacy ``kind.json``) beside it."""
    checkpoint = Path(checkpoint)
    if not checkpoint.is_file():
      raise InputFileNotFound(f"checkpoint not found: {checkpoint}")
    path = contract_path(checkpoint.parent)
    if not path.is_file():
      raise FastStairInputError(
        f"{checkpoint} is not a FastStair checkpoint: no {CONTRACT_FILE} beside it "
        f"(expected {path}, written by `faststair train`)"
      )
    return cls.read(path)

  # --- checks ------------------------------------------------------------------------------
  def require(
    self,
    source: Path | str,
    *,
    stage: str | None = None,
    robot: str | None = None,
    control_dt: float | None = None,
    for_what: str = "",
  ) -> PolicyContract:
    """Insist on a stage, a robot and a policy period; the error names what `source` is
    instead. A policy trained at 50 Hz and fine-tuned, resumed or evaluated at 100 Hz would
    see another MDP (and a resume would switch its rollout length and discount mid-run)."""
    if stage is not None and self.stage != stage:
      raise FastStairInputError(
        f"{for_what or 'this'} needs a checkpoint of stage {stage!r} here, but {source} is of "
        f"stage {self.stage!r}"
      )
    if robot is not None and self.robot != robot:
      raise FastStairInputError(
        f"{source} was trained for robot {self.robot!r}, this run is for {robot!r}"
      )
    if control_dt is not None and abs(self.control.control_dt - control_dt) > 1e-9:
      dt = self.control.control_dt
      raise FastStairInputError(
        f"{source} was trained at a {dt} s control period ({1 / dt:g} Hz); this robot's task "
        f"runs at {control_dt} s ({1 / control_dt:g} Hz)"
      )
    return self

  def check_weights(self, state: Mapping, source: Path | str) -> None:
    """The checkpoint's weights have this contract's shapes: inputs (normaliser and first
    layer) of actor_obs_dim / critic_obs_dim, outputs of action_dim / 1, the hidden layers
    and branches of its networks (one MLP, or the low and high experts). A contract copied from
    another stage or robot, or edited by hand, is named here, before its labels go into an
    export or a run (rather than as a size mismatch from inside torch)."""
    fused = isinstance(self.actor, DualExpertActor)
    branches = {"mlp", "mlp_high"} if fused else {"mlp"}
    want = {
      "actor_state_dict": (self.actor_obs_dim, self.actor.hidden_dims, self.action_dim),
      "critic_state_dict": (self.critic_obs_dim, self.critic_hidden_dims, 1),
    }
    for key, (n_in, hidden, n_out) in want.items():
      weights = state.get(key) or {}
      if key == "critic_state_dict" and not weights:
        continue  # an actor-only file (an exported policy's weights)
      nets: dict[str, list[tuple[int, tuple]]] = {}
      for name, t in weights.items():
        if m := _LAYER.match(name):
          nets.setdefault(m[1], []).append((int(m[2]), tuple(t.shape)))
        elif name.endswith("obs_normalizer._mean") and t.shape[-1] != n_in:
          raise FastStairInputError(self._mismatch(source, f"{key} {name} {tuple(t.shape)}", n_in))
      for net, layers in nets.items():
        layers.sort()
        if layers[0][1][1] != n_in or layers[-1][1][0] != n_out:
          got = f"{key} {net}: {layers[0][1][1]} inputs, {layers[-1][1][0]} outputs"
          raise FastStairInputError(self._mismatch(source, got, n_in, n_out))
        widths = [shape[0] for _, shape in layers[:-1]]
        if tuple(widths) != tuple(hidden):
          got = f"{key} {net}: hidden layers {widths}, the contract says {list(hidden)}"
          raise FastStairInputError(self._mismatch(source, got, n_in, n_out))
      if set(nets) != branches:
        got = f"{key} holds the networks {sorted(nets)}, a {self.actor.TAG} actor's are "
        raise FastStairInputError(self._mismatch(source, got + f"{sorted(branches)}", n_in, n_out))

  def _mismatch(self, source, got: str, n_in: int, n_out: int | None = None) -> str:
    want = f"{n_in} inputs" + (f", {n_out} outputs" if n_out is not None else "")
    return (
      f"{source}: its weights do not match its policy contract ({self.robot} / {self.stage}, "
      f"{want}): {got}"
    )

  # --- what it builds ----------------------------------------------------------------------
  def build_actor(self) -> torch.nn.Module:
    """An empty actor of this architecture (an rsl_rl model), ready for its state dict."""
    import copy

    import torch
    from rsl_rl.models import MLPModel
    from tensordict import TensorDict

    from faststair.rl.lora import DualExpertModel

    model_cls = DualExpertModel if isinstance(self.actor, DualExpertActor) else MLPModel
    obs = TensorDict({"actor": torch.zeros(1, self.actor_obs_dim)}, batch_size=[1])
    return model_cls(
      obs,
      {"actor": ["actor"], "critic": ["actor"]},
      "actor",
      self.action_dim,
      self.actor.hidden_dims,
      self.activation,
      self.obs_normalization,
      copy.deepcopy(dict(self.distribution)),
      **self.actor.model_kwargs(),
    )

  def runner_cfg(self) -> RslRlOnPolicyRunnerCfg:
    """The stage's PPO settings at this policy's rate, with this contract's networks."""
    from faststair.rl.ppo_cfg import stairs_ppo_cfg

    if isinstance(self.actor, DualExpertActor) and self.actor != DualExpertActor(
      hidden_dims=self.actor.hidden_dims
    ):
      # rsl_rl builds the runner's models from class name, hidden sizes, activation,
      # normalisation and distribution only: the switch and LoRA settings are the model's
      # defaults there. Refused rather than trained or played with other ones unannounced.
      raise FastStairInputError(
        f"a runner config carries only the default switch and LoRA settings "
        f"({DualExpertActor(hidden_dims=self.actor.hidden_dims)}), this contract has "
        f"{self.actor}"
      )
    cfg = stairs_ppo_cfg(self.spec, self.robot, self.control.control_dt)
    for net, hidden in ((cfg.actor, self.actor.hidden_dims), (cfg.critic, self.critic_hidden_dims)):
      net.hidden_dims = tuple(hidden)
      net.activation = self.activation
      net.obs_normalization = self.obs_normalization
    cfg.actor.distribution_cfg = dict(self.distribution)
    cfg.clip_actions = self.clip_actions
    return cfg

  # --- how training makes one --------------------------------------------------------------
  @classmethod
  def from_env(
    cls, robot: RobotSpec, spec: StageSpec, env, agent_cfg, inits: Mapping[str, Path]
  ) -> PolicyContract:
    """The contract of the checkpoints of stage `spec` trained on `env` (a built
    ``ManagerBasedRlEnv``) with `agent_cfg` (its PPO config), started from `inits`."""
    from mjlab.rl.exporter_utils import get_base_metadata

    from faststair.engines import engine_of

    if abs(env.step_dt - robot.control_dt) > 1e-9:
      raise ValueError(
        f"the task steps every {env.step_dt} s, robot {robot.name!r} is controlled every "
        f"{robot.control_dt} s (RobotSpec.control_dt)"
      )
    om = env.observation_manager
    deployment = get_base_metadata(env, str(dict(inits)) if inits else "local")
    # Effort limits (the actuators' force range) and velocity limits (the robot's
    # description, where it has them) in the metadata's joint order, for the driver.
    entity = env.scene["robot"]
    effort = {
      a.target.split("/")[-1]: float(env.sim.mj_model.actuator_forcerange[a.id, 1])
      for a in entity.spec.actuators
    }
    names = deployment["joint_names"]
    vel = robot.joint_velocity_limits
    deployment.update(
      joint_effort_limits=[effort.get(n) for n in names],
      joint_velocity_limits=[vel.get(n) for n in names] if vel else None,
    )
    hidden = tuple(agent_cfg.actor.hidden_dims)
    actor: ActorSpec = (
      DualExpertActor(hidden_dims=hidden) if spec.fuses_experts else MlpActor(hidden_dims=hidden)
    )
    return cls(
      stage=spec.name,
      robot=robot.name,
      robot_description=str(robot.description) if robot.description else None,
      actor=actor,
      critic_hidden_dims=tuple(agent_cfg.critic.hidden_dims),
      activation=agent_cfg.actor.activation,
      obs_normalization=bool(agent_cfg.actor.obs_normalization),
      distribution=dict(agent_cfg.actor.distribution_cfg),
      actor_obs_terms=tuple(om.active_terms[ACTOR_GROUP]),
      actor_obs_dims=tuple(int(d[0]) for d in om.group_obs_term_dim[ACTOR_GROUP]),
      critic_obs_dim=int(om.group_obs_dim[CRITIC_GROUP][0]),
      action_dim=int(env.action_manager.total_action_dim),
      action_joint_names=tuple(env.action_manager.get_term(JOINT_POS_ACTION).target_names),
      # The policy period is the task's (robot.control_dt through its decimation).
      control=ControlRate(
        control_dt=float(env.step_dt),
        physics_dt=float(env.physics_dt),
        decimation=int(env.cfg.decimation),
      ),
      engine=engine_of(env),
      clip_actions=agent_cfg.clip_actions,
      init_from={s: str(Path(p).resolve()) for s, p in inits.items()},
      deployment=deployment,
    )

  def with_init_from(self, init_from: Mapping[str, str]) -> PolicyContract:
    return dataclasses.replace(self, init_from=dict(init_from))

  def with_robot_description(self, description: str | None) -> PolicyContract:
    return dataclasses.replace(self, robot_description=description)


def contract_path(stage_dir: Path) -> Path:
  """The policy contract file of `stage_dir`: its ``contract.json``, or the legacy
  ``kind.json`` where only that is there (``contract.json`` where neither is)."""
  path = Path(stage_dir) / CONTRACT_FILE
  legacy = path.parent / LEGACY_CONTRACT_FILE
  return legacy if not path.is_file() and legacy.is_file() else path


_LAYER = re.compile(r"^(mlp\w*)\.(\d+)\.(?:base\.)?weight$")


def _from_v1(d: dict) -> dict:
  """A ``faststair-checkpoint/1`` contract in this version's layout (the same facts: version 1
  kept the actor type in ``actor_class``, the rate and action joints in ``deployment``, and
  called the stage-1-only ablation ``pretrained``; it did not record the networks'
  activation, normalisation and distribution, which were FastStair's only ones)."""
  from faststair.rl.ppo_cfg import ACTION_DISTRIBUTION, ACTIVATION
  from faststair.tasks.stages import canonical_stage

  try:
    dep = dict(Fields({"deployment": d["deployment"]}).obj("deployment").d)
    actor = {"type": d["actor_class"], "hidden_dims": d["actor_hidden_dims"]}
    if d["actor_class"] == DualExpertActor.TAG:
      actor.update(switch=d["switch"], lora=d["lora"])
    control_dt, physics_dt = dep.pop("control_dt"), dep.pop("physics_dt")
    rate = Fields({"control_dt": control_dt, "physics_dt": physics_dt}, "deployment")
    control_dt, physics_dt = rate.number("control_dt"), rate.number("physics_dt")
    if not (0 < control_dt < math.inf and 0 < physics_dt < math.inf):
      raise FieldError(f"deployment's control_dt and physics_dt must be > 0, got {rate.d}")
    decimation = dep.pop("decimation") if "decimation" in dep else round(control_dt / physics_dt)
    terms = d.get("actor_obs_terms") or dep.get("observation_names")
    dims = dep.pop("observation_dims")
    return {
      "format": FORMAT,
      "stage": canonical_stage(Fields(d).text("stage")),
      "robot": d["robot"],
      "robot_description": d.get("robot_description"),
      "actor": actor,
      "critic": {"hidden_dims": d["critic_hidden_dims"]},
      "activation": ACTIVATION,
      "obs_normalization": True,
      "distribution": dict(ACTION_DISTRIBUTION),
      "observations": {"actor": {"terms": terms, "dims": dims}, "critic_dim": d["critic_obs_dim"]},
      "actions": {"dim": d["action_dim"], "joint_names": dep.pop("action_joint_names")},
      "control": {"control_dt": control_dt, "physics_dt": physics_dt, "decimation": decimation},
      "engine": "mjlab",  # the only engine there was
      "clip_actions": dep.pop("clip_actions", None),
      "init_from": d.get("init_from") or {},
      "deployment": dep,
    }
  except KeyError as e:  # the version-1 fields the migration reads (a bug raises elsewhere)
    raise FieldError(
      f"a {LEGACY_FORMAT} contract that lacks {e}, so it cannot be migrated"
    ) from None


def load_policy(checkpoint: Path, map_location: str = "cpu"):
  """``(actor, contract)``: `checkpoint`'s actor in eval mode, its weights checked against
  its contract."""
  from faststair.rl.checkpoints import load_checkpoint

  contract = PolicyContract.of_checkpoint(checkpoint)
  state = load_checkpoint(checkpoint, map_location)
  contract.check_weights(state, checkpoint)
  actor = contract.build_actor()
  actor.load_state_dict(state["actor_state_dict"])
  return actor.eval(), contract


def contract_for_task(robot: RobotSpec, spec: StageSpec) -> PolicyContract:
  """The contract `faststair train` would write for stage `spec` on `robot`, from a one-robot
  build of the task (seconds on a CPU): the real observation and action layout, without a
  training run (`faststair bench policy`, tests)."""
  from faststair.engines import make_env
  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  cfg = stairs_env_cfg(robot, spec, play=True)
  cfg.scene.num_envs = 1
  gen = cfg.scene.terrain.terrain_generator
  gen.num_rows = gen.num_cols = 1
  env = make_env(cfg, "cpu")
  try:
    agent_cfg = stairs_ppo_cfg(spec, robot.name, robot.control_dt)
    return PolicyContract.from_env(robot, spec, env, agent_cfg, {})
  finally:
    env.close()
