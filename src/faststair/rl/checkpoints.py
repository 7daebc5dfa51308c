"""Checkpoint files. What a stage's checkpoints *are* (stage, robot, networks, layouts, rate)
is their `faststair.rl.contract.PolicyContract` (``kind.json`` beside them); this module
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

from pathlib import Path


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
  except Exception as e:  # torch raises many exception types for bad bytes: the file's fault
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
