"""Left-right symmetry for rsl_rl's PPO: data augmentation and the mirror loss (Mittal et al.,
ICRA 2024) for the stair task.

The mirror is the reflection M = diag(1, -1, 1) of the world about a vertical plane (y -> -y).
Every mirror here is a signed permutation of a vector (`SignedPerm`: ``out[..., i] = sign[i] *
x[..., perm[i]]``), and an involution:

- joints (`JointMirror`): each ``left_*`` joint takes its ``right_*`` twin's angle, the
  centre joints their own; a hinge keeps the sign when its axis a is a pseudo-vector that M
  maps to -a (pitch: a along y) and flips it when M keeps a (roll, yaw: a along x or z), since
  M R(a, q) M = R(M a, -q). The sign is read off the model's axes (`joint_mirror_from_model`).
- base-frame vectors (and yaw-frame ones): M_b = diag(1, -1, 1) for linear quantities (base
  linear velocity, projected gravity, the foothold targets), -M_b = diag(-1, 1, -1) for
  angular velocity (a pseudo-vector). A base-frame vector v_b = R^T v_w mirrors to
  (M R M_b)^T M v_w = M_b v_b whichever vertical plane the world is reflected about, so the
  world-frame terms may take the plane y_w = 0: world vectors mirror by M as well.
- the twist command (v_x, v_y, w_z) -> (v_x, -v_y, -w_z).
- the gait clock [sin 2 pi phi, cos 2 pi phi]: the left foot swings for phi in [0, 1/2) and the
  right one for [1/2, 1) (`faststair.tasks.mdp.foothold_command`), so the mirrored robot is at
  phi + 1/2: [-sin 2 pi phi, -cos 2 pi phi].
- the elevation map ``[H * W]`` (flattened x-major from ``[H, W]``, column j at
  y = (j - (W-1)/2) res, `faststair.utils.grid`): y -> -y is j -> W-1-j.
- per-foot terms ``[left, right]``: the feet swap (world-frame vectors also get M).

`MIRRORS` holds one entry per observation term name; `group_mirror` turns a group's layout
(term names and dims, as mjlab's observation manager gives them) into one `SignedPerm` for the
concatenated group and raises, naming the term, where a term has no mirror.
`g1_symmetry_augmentation` is the ``data_augmentation_func`` of rsl_rl's ``symmetry_cfg``.

Joint-space terms are relative to the default pose (``q - q_0``) and actions are scaled
offsets from it; both mirror linearly only if q_0 and the action scale are themselves
symmetric, which holds for mjlab's G1 (tests/rl/test_symmetry.py checks both).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch

from faststair.tasks.names import FOOTHOLD_COMMAND

if TYPE_CHECKING:
  import mujoco
  from tensordict import TensorDict

LEFT, RIGHT = "left_", "right_"
"""Name prefixes of the two sides' joints (mjlab's G1)."""

AXIS_TOL = 1e-3
"""Largest |1 - |cos|| between a joint's axis and its mirrored twin's, and largest mismatch of
their anchors [m], for the model to count as left-right symmetric."""


@dataclass(frozen=True, eq=False)
class SignedPerm:
  """A signed permutation of the last axis: ``out[..., i] = sign[i] * x[..., perm[i]]``.

  perm: ``[D]`` long, sign: ``[D]`` float in {-1, +1} (both on the CPU; moved to the input's
  device on use, once per device).
  """

  perm: torch.Tensor
  sign: torch.Tensor

  def __post_init__(self) -> None:
    if self.perm.dim() != 1 or self.perm.shape != self.sign.shape:
      raise ValueError(
        f"SignedPerm: perm and sign must be [D] alike, got {tuple(self.perm.shape)} and "
        f"{tuple(self.sign.shape)}"
      )
    d = self.perm.numel()
    if not torch.equal(torch.sort(self.perm).values, torch.arange(d)):
      raise ValueError(f"SignedPerm: perm is not a permutation of 0..{d - 1}")
    if not bool(((self.sign == 1) | (self.sign == -1)).all()):
      raise ValueError("SignedPerm: sign entries must be +1 or -1")
    object.__setattr__(self, "_on", {})

  @property
  def dim(self) -> int:
    return self.perm.numel()

  def __call__(self, x: torch.Tensor) -> torch.Tensor:
    """The mirrored ``x`` ``[..., D]``."""
    if x.shape[-1] != self.dim:
      raise ValueError(f"SignedPerm: expected [..., {self.dim}], got {tuple(x.shape)}")
    key = (x.device, x.dtype)
    on = self._on  # type: ignore[attr-defined]
    if key not in on:
      on[key] = (self.perm.to(x.device), self.sign.to(device=x.device, dtype=x.dtype))
    perm, sign = on[key]
    return x.index_select(-1, perm) * sign

  @staticmethod
  def identity(d: int) -> SignedPerm:
    return SignedPerm(torch.arange(d), torch.ones(d))

  @staticmethod
  def diag(sign: Sequence[float]) -> SignedPerm:
    """No permutation, signs only (the vector mirrors)."""
    return SignedPerm(torch.arange(len(sign)), torch.tensor(sign, dtype=torch.float32))

  @staticmethod
  def cat(parts: Sequence[SignedPerm]) -> SignedPerm:
    """The block-diagonal signed permutation of `parts`' consecutive slices."""
    if not parts:
      return SignedPerm(torch.zeros(0, dtype=torch.long), torch.zeros(0))
    offsets = [0]
    for p in parts[:-1]:
      offsets.append(offsets[-1] + p.dim)
    perm = torch.cat([p.perm + o for p, o in zip(parts, offsets, strict=True)])
    return SignedPerm(perm, torch.cat([p.sign for p in parts]))

  def repeat(self, frames: int) -> SignedPerm:
    """The mirror of `frames` stacked copies ``[frames * D]`` (a term's flattened history)."""
    return SignedPerm.cat([self] * frames)


@dataclass(frozen=True, eq=False)
class JointMirror(SignedPerm):
  """The joint mirror in the order `names` (``[J]``): ``mirrored_q[:, i] = sign[i] *
  q[:, perm[i]]``, for joint positions, velocities, accelerations, torques and position
  offsets (actions) alike."""

  names: tuple[str, ...] = ()

  def __post_init__(self) -> None:
    super().__post_init__()
    if len(self.names) != self.dim:
      raise ValueError(f"JointMirror: {len(self.names)} names for {self.dim} joints")

  def reordered(self, names: Sequence[str]) -> JointMirror:
    """The same mirror in the joint order `names` (a permutation of `self.names`)."""
    names = tuple(names)
    index = {n: i for i, n in enumerate(self.names)}
    if sorted(names) != sorted(self.names):
      missing = sorted(set(names) ^ set(self.names))
      raise ValueError(f"JointMirror.reordered: names differ from the mirror's: {missing}")
    old = torch.tensor([index[n] for n in names])  # new position k -> old position old[k]
    new_of_old = torch.empty_like(old)
    new_of_old[old] = torch.arange(len(names))
    return JointMirror(new_of_old[self.perm[old]], self.sign[old].clone(), names)

  def sign_of(self, name: str) -> float:
    return float(self.sign[self.names.index(name)])

  def twin_of(self, name: str) -> str:
    return self.names[int(self.perm[self.names.index(name)])]


def twin_name(name: str, sides: tuple[str, str] = (LEFT, RIGHT)) -> str:
  """The other side's joint name (``left_x`` <-> ``right_x``), or `name` for a centre joint."""
  left, right = sides
  if name.startswith(left):
    return right + name[len(left) :]
  if name.startswith(right):
    return left + name[len(right) :]
  return name


def _hinge_ids(model: mujoco.MjModel, names: Sequence[str], prefix: str) -> list[int]:
  """The joint ids of ``prefix + name`` for each of `names`; a ValueError where one is missing
  or is no hinge."""
  import mujoco

  ids = []
  for n in names:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, prefix + n)
    if jid < 0:
      raise ValueError(f"joint_mirror_from_model: the model has no joint {prefix + n!r}")
    if model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
      raise ValueError(f"joint_mirror_from_model: joint {n!r} is not a hinge")
    ids.append(jid)
  return ids


def joint_mirror_from_model(
  model: mujoco.MjModel,
  joint_names: Sequence[str] | None = None,
  *,
  prefix: str = "",
  sides: tuple[str, str] = (LEFT, RIGHT),
) -> JointMirror:
  """The joint mirror of `model`'s hinges `joint_names` (default: every joint but the free
  one, in model order), looked up as ``prefix + name`` (``"robot/"`` in an mjlab scene).

  Twins pair by name (`twin_name`). The sign comes from the joints' axes in the root body's
  frame at ``qpos0``: joint i takes twin p's angle, and the mirrored rotation R(M a_p, -q_p)
  equals R(a_i, sign q_p) with sign = -a_i . (M a_p) (a_i = -M a_p for pitch: +1; a_i = M a_p
  for roll and yaw: -1). Raises ValueError where a joint is no hinge, has no twin, or its axis
  or anchor is not its twin's mirror (|1 - |cos|| or the anchor gap over `AXIS_TOL`).
  """
  import mujoco
  import numpy as np

  if joint_names is None:
    joint_names = [
      model.joint(j).name[len(prefix) :]
      for j in range(model.njnt)
      if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE and model.joint(j).name.startswith(prefix)
    ]
  names = tuple(joint_names)
  if len(set(names)) != len(names):
    raise ValueError(f"joint_mirror_from_model: repeated joint names in {names}")
  ids = _hinge_ids(model, names, prefix)
  index = {n: i for i, n in enumerate(names)}
  perm = []
  for n in names:
    twin = twin_name(n, sides)
    if twin not in index:
      raise ValueError(f"joint_mirror_from_model: joint {n!r} has no twin {twin!r} in the list")
    perm.append(index[twin])

  data = mujoco.MjData(model)
  mujoco.mj_kinematics(model, data)
  # Axes and anchors in the robot's root-body frame, so the mirror plane is its x-z plane.
  root = int(model.body_rootid[model.jnt_bodyid[ids[0]]])
  rot_w = data.xmat[root].reshape(3, 3)
  axis_r = data.xaxis[ids] @ rot_w  # rows: R^T a_w
  anchor_r = (data.xanchor[ids] - data.xpos[root]) @ rot_w
  m = np.array([1.0, -1.0, 1.0])
  sign = []
  for i, p in enumerate(perm):
    c = -float(axis_r[i] @ (m * axis_r[p]))
    gap = float(np.abs(anchor_r[i] - m * anchor_r[p]).max())
    if abs(1.0 - abs(c)) > AXIS_TOL or gap > AXIS_TOL:
      raise ValueError(
        f"joint_mirror_from_model: joint {names[i]!r} is not the mirror of {names[p]!r} "
        f"(axis cos {c:+.4f}, anchor gap {gap:.4f} m)"
      )
    sign.append(1.0 if c > 0 else -1.0)
  return JointMirror(torch.tensor(perm), torch.tensor(sign), names)


def g1_joint_mirror(joint_names: Sequence[str] | None = None) -> JointMirror:
  """The joint mirror of mjlab's G1 (29 hinges) in the order `joint_names` (default: model
  order, which is mjlab's entity joint order and its ``.*`` JointPositionAction order)."""
  from mjlab.asset_zoo.robots.unitree_g1.g1_constants import get_spec

  return joint_mirror_from_model(get_spec().compile(), joint_names)


# --- observation terms ----------------------------------------------------------------------


@dataclass(frozen=True)
class MirrorContext:
  """What the term mirrors read: the joint mirror in the joint-space terms' order (the robot
  entity's joint order), the one in the action order, and the elevation map's ``(H, W)``."""

  joints: JointMirror
  actions: JointMirror
  map_shape: tuple[int, int] | None = None


TermMirror = Callable[[MirrorContext], SignedPerm]
"""A term's mirror, one frame of it (``[d]``), built from the context."""

_LINEAR = (1.0, -1.0, 1.0)  # M v: polar vectors (velocity, gravity, positions, forces)
_ANGULAR = (-1.0, 1.0, -1.0)  # -M w: pseudo-vectors (angular velocity)


def _vec(*signs: float) -> TermMirror:
  mirror = SignedPerm.diag(signs)
  return lambda ctx: mirror


def _joints(ctx: MirrorContext) -> SignedPerm:
  return ctx.joints


def _actions(ctx: MirrorContext) -> SignedPerm:
  return ctx.actions


def _map(ctx: MirrorContext) -> SignedPerm:
  """Flattened ``[H, W]`` (x-major): cell (i, j) -> (i, W-1-j)."""
  if ctx.map_shape is None:
    raise ValueError("elevation map mirror: MirrorContext.map_shape is not set")
  h, w = ctx.map_shape
  flip_j = torch.arange(w - 1, -1, -1)
  perm = (torch.arange(h)[:, None] * w + flip_j[None, :]).flatten()
  return SignedPerm(perm, torch.ones(h * w))


def _feet(per_foot: Sequence[float]) -> TermMirror:
  """Two feet ``[left (k), right (k)]``: swap them, each entry times `per_foot`."""
  k = len(per_foot)
  mirror = SignedPerm(
    torch.cat((torch.arange(k, 2 * k), torch.arange(k))), torch.tensor(list(per_foot) * 2)
  )
  return lambda ctx: mirror


MIRRORS: dict[str, TermMirror] = {
  # The actor's (paper Sec. III-B-1), in `faststair.tasks.stairs_env_cfg.ACTOR_TERMS`.
  "command": _vec(1.0, -1.0, -1.0),  # (v_x, v_y, w_z) in the base frame
  "base_ang_vel": _vec(*_ANGULAR),
  "projected_gravity": _vec(*_LINEAR),
  "joint_pos": _joints,  # q - q_0, entity joint order
  "joint_vel": _joints,
  "actions": _actions,  # last raw action, action order
  "gait_clock": _vec(-1.0, -1.0),  # phi -> phi + 1/2
  "elevation_map": _map,
  # The critic's privileged extras (`CRITIC_EXTRA_TERMS`).
  "base_lin_vel": _vec(*_LINEAR),
  "base_height": _vec(1.0),
  # log-compressed net contact force per foot, world frame: sign(f) log(1 + |f|) is odd in f,
  # so M commutes with it.
  "foot_contact_forces": _feet(_LINEAR),
  "joint_acc": _joints,
  "joint_torques": _joints,  # qfrc_actuator, entity joint order
  "foothold_target": _vec(*_LINEAR, *_LINEAR),  # target and swing reference, yaw frame
  # mjlab's G1 velocity critic's per-foot scalars (sensor order: left, right).
  "foot_height": _feet((1.0,)),
  "foot_air_time": _feet((1.0,)),
  "foot_contact": _feet((1.0,)),
  # The AMP baseline's discriminator state (`faststair.tasks.mdp.amp_state`): v_b, omega_b,
  # g_b, then absolute q and qdot. Absolute q mirrors like q - q_0 because the joints' zeros
  # are mirror images of each other (the same signed permutation).
  "amp_state": lambda ctx: SignedPerm.cat(
    (
      SignedPerm.diag(_LINEAR),
      SignedPerm.diag(_ANGULAR),
      SignedPerm.diag(_LINEAR),
      ctx.joints,
      ctx.joints,
    )
  ),  # fmt: skip
}
"""Each observation term's mirror, by term name. A new term needs its entry here: without one
`group_mirror` raises, naming it."""


def group_mirror(
  terms: Sequence[str],
  dims: Sequence[int | Sequence[int]],
  ctx: MirrorContext,
  *,
  history: Sequence[int] | None = None,
  mirrors: Mapping[str, TermMirror] = MIRRORS,
) -> SignedPerm:
  """The mirror of a concatenated observation group ``[D]`` whose terms are `terms` with
  `dims` (ints, or mjlab's ``group_obs_term_dim`` 1-tuples), in order.

  A term of dim h d (a flattened history of h frames of the term's own dim d, oldest first)
  mirrors frame by frame; `history` (mjlab's ``history_length`` per term, 0 or 1: none) is
  checked against it when given. Raises ValueError naming the term that has no mirror in
  `mirrors`, or whose dim is not a multiple of its frame's.
  """
  if len(terms) != len(dims):
    raise ValueError(f"group_mirror: {len(terms)} terms but {len(dims)} dims")
  if history is not None and len(history) != len(terms):
    raise ValueError(f"group_mirror: {len(terms)} terms but {len(history)} history lengths")
  missing = [t for t in terms if t not in mirrors]
  if missing:
    raise ValueError(
      f"observation term(s) {', '.join(map(repr, missing))} have no mirror: add one to "
      "faststair.rl.symmetry.MIRRORS"
    )
  parts = []
  for k, (name, dim) in enumerate(zip(terms, dims, strict=True)):
    if not isinstance(dim, int):
      if len(dim) != 1:
        raise ValueError(f"observation term {name!r}: expected a flat dim, got {tuple(dim)}")
      dim = int(dim[0])
    frame = mirrors[name](ctx)
    frames, rest = divmod(dim, frame.dim)
    if rest or frames < 1:
      raise ValueError(
        f"observation term {name!r}: dim {dim} is not a multiple of its mirror's {frame.dim}"
      )
    if history is not None and frames != max(int(history[k]), 1):
      raise ValueError(
        f"observation term {name!r}: dim {dim} is {frames} frames of {frame.dim}, but its "
        f"history_length is {history[k]}"
      )
    parts.append(frame.repeat(frames))
  return SignedPerm.cat(parts)


# --- rsl_rl -------------------------------------------------------------------------------


@dataclass(frozen=True)
class EnvMirrors:
  """The mirrors of one env: per observation group, and of the action vector."""

  groups: dict[str, SignedPerm]
  actions: JointMirror


def env_mirrors(env) -> EnvMirrors:
  """The mirrors of an mjlab ``ManagerBasedRlEnv`` (or a wrapper with ``unwrapped``): the
  joint mirror from the scene's model for the ``robot`` entity's joints, reordered to the
  action terms' ``target_names``, and every concatenated observation group's layout.
  The map shape is the ``foothold`` command's planner grid, where the task has one."""
  env = getattr(env, "unwrapped", env)
  robot = env.scene["robot"]
  joints = joint_mirror_from_model(env.sim.mj_model, robot.joint_names, prefix="robot/")
  am = env.action_manager
  action_names: list[str] = []
  for name in am.active_terms:
    term = am.get_term(name)
    if not hasattr(term, "target_names"):
      raise ValueError(f"action term {name!r} has no target_names: no joint mirror for it")
    action_names += list(term.target_names)
  if len(action_names) != am.total_action_dim:
    raise ValueError(
      f"action terms name {len(action_names)} joints for {am.total_action_dim} actions"
    )
  map_shape = None
  if FOOTHOLD_COMMAND in env.command_manager.active_terms:
    map_shape = tuple(env.command_manager.get_term(FOOTHOLD_COMMAND).cfg.planner.map_shape)
  ctx = MirrorContext(joints=joints, actions=joints.reordered(action_names), map_shape=map_shape)
  om = env.observation_manager
  groups = {}
  for group, terms in om.active_terms.items():
    if not om.group_obs_concatenate[group]:
      raise ValueError(f"observation group {group!r} is not concatenated: no mirror for it")
    history = [om.get_term_cfg(group, t).history_length for t in terms]
    try:
      groups[group] = group_mirror(terms, om.group_obs_term_dim[group], ctx, history=history)
    except ValueError as e:
      raise ValueError(f"observation group {group!r}: {e}") from e
  return EnvMirrors(groups=groups, actions=ctx.actions)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def cached_env_mirrors(env) -> EnvMirrors:
  """`env_mirrors`, built once per (unwrapped) env."""
  env = getattr(env, "unwrapped", env)
  if env not in _CACHE:
    _CACHE[env] = env_mirrors(env)
  return _CACHE[env]


def mirror_observations(obs: TensorDict, mirrors: EnvMirrors) -> TensorDict:
  """Each group of `obs` (``[N, D_g]``) mirrored; raises ValueError for a group the env lacks."""
  from tensordict import TensorDict

  out = {}
  for group in obs.keys():
    if group not in mirrors.groups:
      raise ValueError(f"observation group {group!r} is not one of the env's")
    out[group] = mirrors.groups[group](obs[group])
  return TensorDict(out, batch_size=obs.batch_size, device=obs.device)


def g1_symmetry_augmentation(
  env, obs: TensorDict | None = None, actions: torch.Tensor | None = None
) -> tuple[TensorDict | None, torch.Tensor | None]:
  """rsl_rl's ``symmetry_cfg["data_augmentation_func"]``: ``(obs, actions)`` with the
  originals first and their mirrors after, along the batch dim (``[2 N, ...]``); None stays
  None. `env` is what rsl_rl passes (mjlab's ``RslRlVecEnvWrapper``); its mirrors are built
  on the first call."""
  mirrors = cached_env_mirrors(env)
  obs_aug = None if obs is None else torch.cat((obs, mirror_observations(obs, mirrors)), dim=0)
  act_aug = None if actions is None else torch.cat((actions, mirrors.actions(actions)), dim=0)
  return obs_aug, act_aug
