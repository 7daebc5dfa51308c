"""Building a task's environment the way every FastStair command does."""

from __future__ import annotations

from typing import TYPE_CHECKING

from faststair.utils.console import quiet_stdout, quiet_warp

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv, ManagerBasedRlEnvCfg


def make_env(cfg: ManagerBasedRlEnvCfg, device: str, *, verbose: bool = False) -> ManagerBasedRlEnv:
  """mjlab's ``ManagerBasedRlEnv(cfg, device)``. Quiet unless `verbose`: mjlab prints a table
  of every manager's terms at each build and Warp a line per kernel module it loads, tens of
  lines a command would repeat for each policy and condition (`faststair.utils.console`)."""
  from mjlab.envs import ManagerBasedRlEnv

  if not verbose:
    quiet_warp()
  with quiet_stdout(not verbose):
    return ManagerBasedRlEnv(cfg=cfg, device=device)
