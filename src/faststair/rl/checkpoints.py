"""Checkpoint files. What a stage's checkpoints *are* (stage, robot, networks, layouts, rate)
is their `faststair.rl.contract.PolicyContract` (``contract.json`` beside them); this module
loads and converts the files themselves.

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

import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal, get_args

from faststair.utils.errors import FastStairInputError, InputFileNotFound


def load_checkpoint(checkpoint: Path, map_location: str = "cpu") -> dict:
  """An rsl_rl checkpoint, loaded with ``weights_only=True``: tensors and plain data only, so a
  crafted file cannot run code (a pickle may name any callable). Every checkpoint FastStair and
  rsl_rl 5 write is such data (mjlab's migrations of rsl_rl < 4 files are not carried over). A
  damaged, foreign or code-carrying file is a `FastStairInputError` naming it."""
  import torch

  checkpoint = Path(checkpoint)
  if not checkpoint.is_file():
    raise InputFileNotFound(f"checkpoint not found: {checkpoint}")
  try:
    state = torch.load(checkpoint, map_location=map_location, weights_only=True)
  except Exception as e:  # torch raises many exception types for bad bytes: the file's fault
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    # torch's wording differs by version: "Unsupported global: GLOBAL m.f", or "unsupported
    # GLOBAL m.f whose module m is blocked".
    code = [ln for ln in lines if "global" in ln.lower() and "GLOBAL" in ln]
    if code:
      raise FastStairInputError(
        f"{checkpoint} names code to run on loading ({code[0][:160]}): refused without "
        "running it; FastStair writes only tensors and plain data"
      ) from None
    first = lines[0][:120] if lines else ""
    raise FastStairInputError(
      f"{checkpoint} is damaged or truncated, not a readable torch checkpoint "
      f"({e.__class__.__name__}{': ' + first if first else ''})"
    ) from None
  if not isinstance(state, dict) or "actor_state_dict" not in state:
    raise FastStairInputError(f"{checkpoint} holds no actor_state_dict: not an rsl_rl checkpoint")
  return state


INFOS_KEY = "faststair"
"""Key of FastStair's own entries in a checkpoint's ``infos`` (`RunRecord`)."""

CheckpointForm = Literal["full", "compact"]


@dataclass(frozen=True, kw_only=True)
class RunRecord:
  """FastStair's entries in a checkpoint's ``infos[INFOS_KEY]``: what a resume needs beyond
  rsl_rl's weights and optimiser. Written by `FastStairRunner.save`, read by its ``load``, by
  `compact_state` and by ``faststair chunk``."""

  learning_rate: float
  """The adaptive schedule's current learning rate (a compact resume restores it)."""
  env_steps: int
  """Env steps of the whole run, resumes included."""
  train_s: float
  """Training wall time [s] of the whole run, resumes included."""
  form: CheckpointForm
  """``full`` (with Adam's moments) or ``compact`` (without: the committed form)."""
  terrain_levels: Any = None
  """``[num_envs]`` int16 tensor: each env's curriculum level, or None (no curriculum grid)."""
  terrain_types: Any = None
  """``[num_envs]`` int16 tensor: each env's terrain column, beside `terrain_levels`."""

  def to_infos(self) -> dict:
    """The ``infos[INFOS_KEY]`` entry (tensors and plain data: ``weights_only`` loads it)."""
    out = {
      "learning_rate": float(self.learning_rate),
      "env_steps": int(self.env_steps),
      "train_s": float(self.train_s),
      "form": self.form,
    }
    if self.terrain_levels is not None:
      out["terrain_levels"], out["terrain_types"] = self.terrain_levels, self.terrain_types
    return out

  @classmethod
  def of(cls, state: dict, source: Path | str) -> RunRecord | None:
    """The record in a loaded checkpoint, or None where it has no FastStair entry (an rsl_rl
    or mjlab checkpoint: its run's counters are unknown). An entry missing a field is an
    error naming `source` and the field, never a default."""
    ours = (state.get("infos") or {}).get(INFOS_KEY)
    if ours is None:
      return None
    if not isinstance(ours, dict):
      raise FastStairInputError(f"{source}: infos.{INFOS_KEY} is not a mapping")
    for key in ("learning_rate", "env_steps", "train_s", "form"):
      if key not in ours:
        raise FastStairInputError(f"{source}: infos.{INFOS_KEY} has no {key!r}")
    if ours["form"] not in get_args(CheckpointForm):
      raise FastStairInputError(
        f"{source}: infos.{INFOS_KEY}.form is {ours['form']!r}, not one of "
        f"{list(get_args(CheckpointForm))}"
      )
    if ("terrain_levels" in ours) != ("terrain_types" in ours):
      raise FastStairInputError(
        f"{source}: infos.{INFOS_KEY} holds only one of terrain_levels and terrain_types"
      )
    return cls(
      learning_rate=float(ours["learning_rate"]),
      env_steps=int(ours["env_steps"]),
      train_s=float(ours["train_s"]),
      form=ours["form"],
      terrain_levels=ours.get("terrain_levels"),
      terrain_types=ours.get("terrain_types"),
    )


DISCRIMINATOR_KEY = "amp_discriminator_state_dict"
"""The AMP baseline's discriminator in a checkpoint (`faststair.rl.amp_ppo`), kept compact."""
AMP_SETTINGS_KEY = "amp_settings"
"""The AMP baseline's recorded settings (clips, discriminator), kept compact."""


def is_compact(state: dict) -> bool:
  """Whether a loaded checkpoint holds no optimiser state (the committed form)."""
  return "optimizer_state_dict" not in state


def compact_state(state: dict, source: Path | str = "checkpoint") -> dict:
  """The committed form of a loaded full (or compact) checkpoint: weights and normalisers,
  iteration and infos, with the learning rate moved into the infos; no optimiser moments."""
  for key in ("actor_state_dict", "critic_state_dict", "iter"):
    if key not in state:
      raise FastStairInputError(f"{source}: not an rsl_rl checkpoint, it has no {key!r}")
  infos = dict(state.get("infos") or {})
  record = RunRecord.of(state, source)
  if record is None:
    if is_compact(state):
      raise FastStairInputError(
        f"{source}: records no learning rate (neither optimiser nor infos.{INFOS_KEY})"
      )
    record = RunRecord(learning_rate=0.0, env_steps=0, train_s=0.0, form="full")
  if not is_compact(state):
    # The optimiser's rate is the one in effect (the record's is the same for FastStair's own).
    lr = float(state["optimizer_state_dict"]["param_groups"][0]["lr"])
    record = replace(record, learning_rate=lr)
  infos[INFOS_KEY] = replace(record, form="compact").to_infos()
  compact = {
    "actor_state_dict": state["actor_state_dict"],
    "critic_state_dict": state["critic_state_dict"],
    "iter": int(state["iter"]),
    "infos": infos,
  }
  for key in (DISCRIMINATOR_KEY, AMP_SETTINGS_KEY):
    # The AMP baseline's discriminator and settings are part of the run (its style reward),
    # not an optimiser's state: a resume without them would restart or change the reward.
    if key in state:
      compact[key] = state[key]
  return compact


def write_compact(checkpoint: Path, dst: Path) -> Path:
  """Write the compact form of `checkpoint` to `dst` (atomically); returns `dst`."""
  import torch

  from faststair.utils.io import atomic_path

  state = compact_state(load_checkpoint(checkpoint), checkpoint)
  with atomic_path(Path(dst)) as tmp:
    torch.save(state, tmp)
  return Path(dst)


# --- a stage directory's checkpoints --------------------------------------------------------
CHECKPOINT = re.compile(r"^model_(\d+)\.pt$")
"""A checkpoint's file name; the group is its iteration."""


@dataclass(frozen=True, kw_only=True, eq=False)
class Checkpoint:
  """One ``model_<iteration>.pt`` of a stage directory, and its contents once read."""

  path: Path
  iteration: int
  state: dict | None = None
  """The loaded file (`load_checkpoint`, on the CPU) once something has read it, handed on so
  that it is not read again; None until then."""

  @property
  def form(self) -> Literal["full", "compact"] | None:
    """full (with the optimiser) or compact (`compact_state`); None before the file is read."""
    if self.state is None:
      return None
    return "compact" if is_compact(self.state) else "full"

  def loaded(self) -> Checkpoint:
    """This checkpoint with its `state` (read now unless it was already)."""
    return self if self.state is not None else replace(self, state=load_checkpoint(self.path))

  def __eq__(self, other: object) -> bool:
    if not isinstance(other, Checkpoint):
      return NotImplemented
    return (self.path, self.iteration) == (other.path, other.iteration)

  def __hash__(self) -> int:
    return hash((self.path, self.iteration))


def list_checkpoints(stage_dir: Path) -> list[Checkpoint]:
  """The ``model_<iter>.pt`` of `stage_dir`, newest first (none read)."""
  matched = ((p, CHECKPOINT.match(p.name)) for p in Path(stage_dir).glob("model_*.pt"))
  found = [Checkpoint(path=p, iteration=int(m[1])) for p, m in matched if m]
  return sorted(found, key=lambda c: c.iteration, reverse=True)


def latest_checkpoint(stage_dir: Path) -> Checkpoint | None:
  """The newest ``model_<iter>.pt`` in `stage_dir` (not read), or None."""
  found = list_checkpoints(stage_dir)
  return found[0] if found else None


def resumable_checkpoint(stage_dir: Path) -> Checkpoint | None:
  """The newest checkpoint of `stage_dir` that loads, read (its `state` set). A damaged newest
  one (a write cut short outside FastStair's atomic saves, a bad copy) is named, renamed to
  ``*.damaged`` and the one before it used; two damaged in a row is an error: nothing more is
  skipped without a word."""
  found = list_checkpoints(stage_dir)
  damaged = []
  for checkpoint in found[:2]:
    try:
      checkpoint = checkpoint.loaded()
    except ValueError as e:
      damaged.append((checkpoint.path, str(e)))
      continue
    for bad, why in damaged:
      # Renamed aside, kept for inspection: left in place it would become the stage's
      # "newest" checkpoint again (and the next stage's init) if this run ends before it.
      bad.rename(bad.with_name(bad.name + ".damaged"))
      print(f"[faststair] {why}; moved to {bad.name}.damaged, resuming from {checkpoint.path.name}")
    return checkpoint
  if damaged:
    raise FastStairInputError(f"cannot resume {stage_dir}: " + "; ".join(w for _, w in damaged))
  return None
