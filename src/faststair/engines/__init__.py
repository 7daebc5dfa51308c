"""The engines that run the one stair task: mjlab (MuJoCo Warp; GPUs, and the reference) and
``mujoco`` (MuJoCo C batched by mjbatch; CPUs). Both build mjlab's `ManagerBasedRlEnv` from the
same task config, so every term, command, event and the planner call is the same code on
both."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Annotated, Literal

import tyro

from faststair.utils.console import quiet_stdout, quiet_warp
from faststair.utils.errors import FastStairInputError

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv, ManagerBasedRlEnvCfg

Engine = Literal["auto", "mjlab", "mujoco"]
"""``auto``: mujoco on a CPU device, mjlab on CUDA."""
ENGINES = ("auto", "mjlab", "mujoco")
EngineName = Literal["mjlab", "mujoco"]
"""An engine as it ran (``auto`` resolved): what results files record."""
ENGINE_NAMES: tuple[EngineName, ...] = ("mjlab", "mujoco")
ENGINE_WORDS: dict[EngineName, str] = {"mjlab": "MuJoCo Warp (mjlab)", "mujoco": "MuJoCo C"}
"""How reports name each engine."""

EngineOption = Annotated[
  Engine,
  tyro.conf.arg(
    help="Physics engine: mujoco (MuJoCo C, N envs batched by mjbatch: CPUs), mjlab (MuJoCo "
    "Warp: GPUs, and the reference), or auto (mujoco on a CPU device, mjlab on CUDA)."
  ),
]
"""The ``--engine`` option of every command that builds the task's envs."""
ThreadsOption = Annotated[
  int | None,
  tyro.conf.arg(help="Threads of the mujoco engine (default: every core of this machine)."),
]
"""The ``--threads`` option beside ``--engine``."""


def resolve_engine(engine: str, device: str) -> EngineName:
  """The engine `engine` names on the resolved `device`; a combination that cannot run is a
  `FastStairInputError` naming it."""
  if engine not in ENGINES:
    raise FastStairInputError(f"--engine must be one of {', '.join(ENGINES)}; got {engine!r}")
  cuda = str(device).startswith("cuda")
  if engine == "auto":
    return "mjlab" if cuda else "mujoco"
  if engine == "mujoco" and cuda:
    raise FastStairInputError(
      f"--engine mujoco runs on the CPU; got --device {device} (use --engine mjlab)"
    )
  return engine


def default_threads() -> int:
  """The CPU engine's default thread count: the cores this process may use."""
  return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def check_threads(threads: int | None) -> int:
  """`threads` (None: every core), or a `FastStairInputError` naming it when out of [1, cores]."""
  cores = default_threads()
  if threads is None:
    return cores
  if not 1 <= threads <= cores:
    raise FastStairInputError(f"--threads must be in [1, {cores}] (the cores here), got {threads}")
  return threads


def engine_of(env: ManagerBasedRlEnv) -> EngineName:
  """The engine a built env runs on."""
  from faststair.engines.mujoco_c import MujocoCRlEnv

  return "mujoco" if isinstance(env, MujocoCRlEnv) else "mjlab"


def make_env(
  cfg: ManagerBasedRlEnvCfg,
  device: str,
  *,
  engine: str = "mjlab",
  threads: int | None = None,
  verbose: bool = False,
  render_mode: str | None = None,
) -> ManagerBasedRlEnv:
  """mjlab's ``ManagerBasedRlEnv(cfg, device, render_mode)`` on `engine` (``mjlab``, ``mujoco``
  or ``auto``; `threads` for mujoco, default every core). Quiet unless `verbose`: mjlab prints
  a table of every manager's terms at each build and Warp a line per kernel module it loads
  (`faststair.utils.console`). ``render_mode="rgb_array"``: ``env.render()`` returns a frame of
  mjlab's offscreen renderer; a machine that cannot render is a `RendererUnavailable`."""
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.utils.video import open_renderer

  engine = resolve_engine(engine, device)
  threads = check_threads(threads)
  if engine == "mujoco":
    from faststair.engines.mujoco_c import MujocoCRlEnv

    def build():
      return MujocoCRlEnv(cfg, device, threads=threads, render_mode=render_mode)
  else:

    def build():
      return ManagerBasedRlEnv(cfg=cfg, device=device, render_mode=render_mode)

  if not verbose:
    quiet_warp()
  with quiet_stdout(not verbose):
    return build() if render_mode is None else open_renderer(build)
