"""`faststair bench policy`: ONNX Runtime latency of one control step, single-threaded.

The paper's robot runs its policy at 100 Hz on an RK3588; one inference must take well under
the 10 ms control period. The budget reported is the policy's own control period (its
metadata's ``control_dt``: 10 ms for Oli, 20 ms for the G1 at mjlab's 50 Hz). Without --onnx
the bench exports an untrained unified (dual-expert LoRA) policy of the G1's size, so it runs
on a fresh install.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(kw_only=True)
class BenchPolicyArgs:
  """Single-thread ONNX Runtime inference latency per control step."""

  onnx: Path | None = None
  """An exported policy (faststair export); default: a fresh unified G1-sized policy."""
  runs: int = 2000
  warmup: int = 100
  threads: int = 1
  """ONNX Runtime intra-op threads (1: as on the robot's policy core)."""
  out: Path | None = None

  def run(self) -> dict:
    return bench_policy(self)


def _untrained_unified_policy(path: Path) -> Path:
  import torch

  from faststair.rl.export import build_actor, export_policy
  from faststair.rl.lora import LORA_ALPHA, LORA_RANK
  from faststair.robots import robot_spec
  from faststair.utils.io import write_json_atomic

  kind = {
    "format": "faststair-checkpoint/1",
    "stage": "lora",
    "robot": "g1",
    "actor_class": "dual-expert",
    "actor_hidden_dims": [512, 256, 128],
    "actor_obs_dim": 1023,
    "action_dim": 29,
    "actor_obs_terms": ["all"],
    "switch": {"obs_index": 0, "vx": 0.8},
    "lora": {"rank": LORA_RANK, "alpha": LORA_ALPHA},
    "deployment": {"control_dt": robot_spec("g1").control_dt, "observation_dims": [1023]},
  }
  ckpt = path / "model_0.pt"
  torch.save({"actor_state_dict": build_actor(kind).state_dict()}, ckpt)
  write_json_atomic(path / "kind.json", kind)
  return export_policy(ckpt, path / "policy.onnx")


def bench_policy(args: BenchPolicyArgs) -> dict:
  import onnxruntime as ort

  from faststair.rl.export import read_metadata

  if args.onnx is not None:
    if not args.onnx.is_file():
      raise FileNotFoundError(f"--onnx {args.onnx}: no such file")
    read_metadata(args.onnx)  # a damaged file, or a .pt, named before ONNX Runtime sees it
  with tempfile.TemporaryDirectory() as tmp:
    path = args.onnx or _untrained_unified_policy(Path(tmp))
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = args.threads
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    control_dt = read_metadata(path).get("control_dt")  # None: not a FastStair export
    inp = sess.get_inputs()[0]
    obs = np.random.default_rng(0).standard_normal((1, inp.shape[1])).astype(np.float32)
    for _ in range(args.warmup):
      sess.run(None, {inp.name: obs})
    times = []
    for i in range(args.runs):
      obs[0, 0] = 0.4 if i % 2 else 1.2  # alternate both sides of the switch
      start = time.perf_counter()
      sess.run(None, {inp.name: obs})
      times.append(time.perf_counter() - start)
  us = np.array(times) * 1e6
  result = {
    "onnx": str(args.onnx) if args.onnx else "untrained unified G1 policy",
    "threads": args.threads,
    "median_us": float(statistics.median(us)),
    "p99_us": float(np.percentile(us, 99)),
    "max_us": float(us.max()),
    "control_dt_s": control_dt,
    "budget_us": 1e6 * control_dt if control_dt else None,
  }
  budget = f" (budget {1e3 * control_dt:.0f} ms at {1 / control_dt:.0f} Hz)" if control_dt else ""
  print(
    f"ONNX Runtime, {args.threads} thread(s), {args.runs} runs: median "
    f"{result['median_us']:.0f} us, p99 {result['p99_us']:.0f} us, max {result['max_us']:.0f} us "
    f"per control step{budget}"
  )
  if args.out is not None:
    args.out.write_text(json.dumps(result, indent=2) + "\n")
  return result
