"""Peer simulators as anchors of `faststair bench env`: what a CPU user could run instead,
timed in the same process, at the same N, threads and actions.

EnvPool's native C++ port of MuJoCo Playground's G1 (``G1JoystickFlatTerrain-v1``: a box sole
per foot, feet-only collisions, 10 substeps of 2 ms, flat ground) is the one anchor: the
``peers`` extra installs it (``pip install -e ".[peers]"``: ``envpool==1.2.5`` and its
Playground humanoid assets, Python 3.11). Without it the anchor is skipped.
"""

from __future__ import annotations

import importlib.util
import time

from faststair.rl.bench_result import PeerThroughput

ENVPOOL_TASK = "G1JoystickFlatTerrain-v1"
"""EnvPool's MuJoCo Playground G1 on flat ground."""


def envpool_available() -> bool:
  """Whether the ``envpool`` package is importable (the ``peers`` extra)."""
  return importlib.util.find_spec("envpool") is not None


def envpool_throughput(
  num_envs: int, threads: int, steps: int, warmup: int, actions: str, seed: int = 0
) -> PeerThroughput | None:
  """EnvPool's `ENVPOOL_TASK` stepped synchronously (batch = all `num_envs`) on `threads`
  threads for `steps` steps after `warmup`, under zero actions or N(0, 1) draws
  (``actions="policy"``, as a fresh Gaussian policy of std 1 draws them); None when EnvPool
  is not installed."""
  if not envpool_available():
    return None
  import envpool
  import numpy as np

  from faststair.bench.memory import release_freed_memory, resident_bytes

  release_freed_memory()
  before = resident_bytes()
  env = envpool.make_gymnasium(
    ENVPOOL_TASK, num_envs=num_envs, batch_size=num_envs, num_threads=threads, seed=seed
  )
  try:
    env.reset()
    shape = (num_envs, *env.action_space.shape)
    rng = np.random.default_rng(seed)

    def draw() -> np.ndarray:
      if actions == "zero":
        return np.zeros(shape, np.float32)
      return rng.standard_normal(shape, dtype=np.float32)

    for _ in range(warmup):
      env.step(draw())
    batches = [draw() for _ in range(steps)]  # drawn outside the timed loop
    start = time.perf_counter()
    for a in batches:
      env.step(a)
    elapsed = time.perf_counter() - start
    after = resident_bytes()
  finally:
    env.close()
  return PeerThroughput(
    task=ENVPOOL_TASK,
    env_steps_per_s=num_envs * steps / elapsed,
    ms_per_step=1e3 * elapsed / steps,
    memory_gib=None if before is None or after is None else (after - before) / 2**30,
  )
