"""Building a task's environment the way every FastStair command does."""

from __future__ import annotations

from typing import TYPE_CHECKING

from faststair.utils.console import quiet_stdout, quiet_warp

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv, ManagerBasedRlEnvCfg


def make_env(
  cfg: ManagerBasedRlEnvCfg,
  device: str,
  *,
  verbose: bool = False,
  render_mode: str | None = None,
) -> ManagerBasedRlEnv:
  """mjlab's ``ManagerBasedRlEnv(cfg, device, render_mode)``. Quiet unless `verbose`: mjlab
  prints a table of every manager's terms at each build and Warp a line per kernel module it
  loads, tens of lines a command would repeat for each policy and condition
  (`faststair.utils.console`). ``render_mode="rgb_array"``: ``env.render()`` returns a frame of
  mjlab's offscreen renderer (with the terms' debug visuals); a machine that cannot render is
  a `RendererUnavailable` naming the packages it lacks."""
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.utils.video import open_renderer

  if not verbose:
    quiet_warp()
  with quiet_stdout(not verbose):
    if render_mode is None:
      return ManagerBasedRlEnv(cfg=cfg, device=device)
    return open_renderer(lambda: ManagerBasedRlEnv(cfg=cfg, device=device, render_mode=render_mode))
