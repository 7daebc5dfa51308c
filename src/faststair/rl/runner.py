"""The training runner: mjlab's rsl_rl runner with atomic checkpoints."""

from __future__ import annotations

import os
from pathlib import Path

from mjlab.rl import MjlabOnPolicyRunner

from faststair.utils.io import atomic_path


class FastStairRunner(MjlabOnPolicyRunner):
  """Writes every checkpoint to a temporary file first and renames it into place, so an
  interruption (Ctrl-C, a pre-empted job) never leaves a truncated ``model_<iter>.pt``."""

  def save(self, path: str, infos=None) -> None:
    with atomic_path(Path(path)) as tmp:
      super().save(str(tmp), infos)

  def load(self, path: str, *args, **kwargs) -> dict:
    if not os.path.isfile(path):
      raise FileNotFoundError(f"checkpoint not found: {path}")
    return super().load(path, *args, **kwargs)
