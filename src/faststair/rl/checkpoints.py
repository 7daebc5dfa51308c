"""Checkpoint kinds: each stage directory carries a ``kind.json`` describing its checkpoints
(stage, robot, observation layout, network, deployment metadata), so that a stage given the
wrong kind of checkpoint refuses it before building anything.

Two forms of ``model_<iter>.pt``:

- **full** (what `faststair train` writes): rsl_rl's actor and critic state dicts (weights and
  observation normalisers), Adam's moments and step counts, the iteration and the infos. A
  resume from it continues the optimiser exactly.
- **compact** (what is committed under ``checkpoints/`` and returned from a GPU chunk; see
  `compact_state`): the same without the optimiser, about a third of the size (5.7 MB for a
  G1 stage-1 checkpoint instead of 17.1 MB). Its infos keep the adapted learning rate and the
  run's counters and the terrain curriculum. Resuming from it re-estimates Adam's moments
  (`FastStairRunner.load`). Neither form resumes bit-exactly: the env is rebuilt (new
  episodes; the seed moves on with the iteration), as in any rsl_rl resume.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

KIND_FILE = "kind.json"
FORMAT = "faststair-checkpoint/1"


REQUIRED_KIND_KEYS = (
  "stage", "robot", "actor_class", "actor_hidden_dims", "critic_hidden_dims", "actor_obs_dim",
  "critic_obs_dim", "action_dim", "deployment",
)  # fmt: skip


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
  return read_kind_file(kind_path)


def read_kind_file(kind_path: Path) -> dict:
  """A ``kind.json``: valid JSON, an object, this format, every key a reader needs."""
  try:
    kind = json.loads(Path(kind_path).read_text())
  except (json.JSONDecodeError, UnicodeDecodeError) as e:
    raise ValueError(f"{kind_path} is not valid JSON ({e})") from None
  if not isinstance(kind, dict):
    raise ValueError(f"{kind_path} holds a JSON {type(kind).__name__}, not a checkpoint kind")
  if kind.get("format") != FORMAT:
    raise ValueError(
      f"{kind_path}: unknown checkpoint format {kind.get('format')!r}, expected {FORMAT}"
    )
  missing = [k for k in REQUIRED_KIND_KEYS if k not in kind]
  if missing:
    raise ValueError(f"{kind_path} lacks {missing}: not a complete checkpoint kind")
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
  """An rsl_rl checkpoint, loaded with ``weights_only=True``: tensors and plain data only, so a
  crafted file cannot run code (a pickle may name any callable). Every checkpoint FastStair and
  rsl_rl 5 write is such data (mjlab's migrations of rsl_rl < 4 files are not carried over). A
  damaged, foreign or code-carrying file is a ValueError naming it."""
  import torch

  checkpoint = Path(checkpoint)
  if not checkpoint.is_file():
    raise FileNotFoundError(f"checkpoint not found: {checkpoint}")
  try:
    state = torch.load(checkpoint, map_location=map_location, weights_only=True)
  except Exception as e:  # torch raises many kinds for bad bytes; each is the file's fault
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    # torch's wording differs by version: "Unsupported global: GLOBAL m.f", or "unsupported
    # GLOBAL m.f whose module m is blocked".
    code = [ln for ln in lines if "global" in ln.lower() and "GLOBAL" in ln]
    if code:
      raise ValueError(
        f"{checkpoint} names code to run on loading ({code[0][:160]}): refused without "
        "running it; FastStair writes only tensors and plain data"
      ) from None
    first = lines[0][:120] if lines else ""
    raise ValueError(
      f"{checkpoint} is damaged or truncated, not a readable torch checkpoint "
      f"({e.__class__.__name__}{': ' + first if first else ''})"
    ) from None
  if not isinstance(state, dict) or "actor_state_dict" not in state:
    raise ValueError(f"{checkpoint} holds no actor_state_dict: not an rsl_rl checkpoint")
  return state


_LAYER = re.compile(r"^(mlp\w*)\.(\d+)\.(?:base\.)?weight$")


def require_weights_match(state: dict, kind: dict, checkpoint: Path) -> None:
  """The weights' shapes agree with ``kind.json``: inputs (normaliser and first layer) of
  ``actor_obs_dim`` / ``critic_obs_dim``, outputs of ``action_dim`` / 1. A kind copied from
  another stage or robot is named here, before its labels go into an export or a run."""
  want = {
    "actor_state_dict": (kind["actor_obs_dim"], kind["action_dim"]),
    "critic_state_dict": (kind["critic_obs_dim"], 1),
  }
  for key, (n_in, n_out) in want.items():
    weights = state.get(key) or {}
    if key == "critic_state_dict" and not weights:
      continue  # an actor-only file (an exported policy's weights)
    nets: dict[str, list[tuple[int, tuple]]] = {}
    for name, t in weights.items():
      if m := _LAYER.match(name):
        nets.setdefault(m[1], []).append((int(m[2]), tuple(t.shape)))
      elif name.endswith("obs_normalizer._mean") and t.shape[-1] != n_in:
        raise ValueError(_mismatch(checkpoint, kind, f"{key} {name} {tuple(t.shape)}", n_in))
    for net, layers in nets.items():
      layers.sort()
      if layers[0][1][1] != n_in or layers[-1][1][0] != n_out:
        got = f"{key} {net}: {layers[0][1][1]} inputs, {layers[-1][1][0]} outputs"
        raise ValueError(_mismatch(checkpoint, kind, got, n_in, n_out))


def _mismatch(checkpoint: Path, kind: dict, got: str, n_in: int, n_out: int | None = None) -> str:
  want = f"{n_in} inputs" + (f", {n_out} outputs" if n_out is not None else "")
  return (
    f"{checkpoint}: its weights do not match its kind.json ({kind['robot']} / {kind['stage']}, "
    f"{want}): {got}"
  )


INFOS_KEY = "faststair"
"""Key of FastStair's own entries in a checkpoint's ``infos``: ``learning_rate`` (the adaptive
schedule's current value), ``env_steps`` and ``train_s`` (cumulative over resumes) and
``form`` (``"full"`` or ``"compact"``)."""


def is_compact(state: dict) -> bool:
  """Whether a loaded checkpoint holds no optimiser state (the committed form)."""
  return "optimizer_state_dict" not in state


def compact_state(state: dict) -> dict:
  """The committed form of a loaded full (or compact) checkpoint: weights and normalisers,
  iteration and infos, with the learning rate moved into the infos; no optimiser moments."""
  for key in ("actor_state_dict", "critic_state_dict", "iter"):
    if key not in state:
      raise ValueError(f"not an rsl_rl checkpoint: it has no {key!r}")
  infos = dict(state.get("infos") or {})
  ours = dict(infos.get(INFOS_KEY) or {})
  if not is_compact(state):
    ours["learning_rate"] = float(state["optimizer_state_dict"]["param_groups"][0]["lr"])
  if "learning_rate" not in ours:
    raise ValueError("the checkpoint records no learning rate (neither optimiser nor infos)")
  ours["form"] = "compact"
  infos[INFOS_KEY] = ours
  return {
    "actor_state_dict": state["actor_state_dict"],
    "critic_state_dict": state["critic_state_dict"],
    "iter": int(state["iter"]),
    "infos": infos,
  }


def write_compact(checkpoint: Path, dst: Path) -> Path:
  """Write the compact form of `checkpoint` to `dst` (atomically); returns `dst`."""
  import torch

  from faststair.utils.io import atomic_path

  state = compact_state(load_checkpoint(checkpoint))
  with atomic_path(Path(dst)) as tmp:
    torch.save(state, tmp)
  return Path(dst)
