"""`faststair bench policy`: ONNX Runtime latency of one control step, single-threaded.

The paper's robot runs its policy at 100 Hz on an RK3588; one inference must take well under
the 10 ms control period. The budget reported is the policy's own control period (its
metadata's ``control_dt``: 10 ms for Oli, 20 ms for the G1 at mjlab's 50 Hz). Without --onnx
the bench exports an untrained unified (dual-expert LoRA) policy of the robot's real task
layout (a one-robot build of the task gives its contract), so it runs on a fresh install.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from faststair.robots.spec import RobotDescription
from faststair.utils.errors import InputFileNotFound

SWITCH_PROBE = 0.4
"""Commanded v_x this far [m/s] below and above a unified policy's switch, alternately: each
branch is timed (0.4 and 1.2 m/s at the paper's 0.8 m/s switch)."""


@dataclass(kw_only=True)
class BenchPolicyArgs:
  """Single-thread ONNX Runtime inference latency per control step."""

  onnx: Path | None = None
  """An exported policy (faststair export); default: an untrained unified (stage-3) policy of
  --robot's task."""
  robot: str = "g1"
  """Robot of the default policy (g1, oli); ignored with --onnx."""
  robot_description: RobotDescription = None
  runs: int = 2000
  warmup: int = 100
  threads: int = 1
  """ONNX Runtime intra-op threads (1: as on the robot's policy core)."""
  out: Path | None = None

  def run(self) -> dict:
    return bench_policy(self)


def _untrained_unified_policy(path: Path, robot_name: str, description: Path | None) -> Path:
  """An untrained stage-3 policy of `robot`'s real task layout, exported to ONNX: the contract
  comes from a one-robot build of the task, as training writes it."""
  import torch

  from faststair.rl.contract import contract_for_task
  from faststair.rl.export import export_policy
  from faststair.robots import robot_spec
  from faststair.tasks.stages import LORA

  contract = contract_for_task(robot_spec(robot_name, description), LORA)
  stage_dir = path / LORA.name
  stage_dir.mkdir()
  torch.save({"actor_state_dict": contract.build_actor().state_dict()}, stage_dir / "model_0.pt")
  contract.write(stage_dir)
  return export_policy(stage_dir / "model_0.pt", path / "policy.onnx")


def bench_policy(args: BenchPolicyArgs) -> dict:
  import numpy as np
  import onnxruntime as ort

  from faststair.rl.export import PolicyMetadata

  if args.onnx is not None:
    if not args.onnx.is_file():
      raise InputFileNotFound(f"--onnx {args.onnx}: no such file")
    # A damaged file, a .pt or one without FastStair's metadata, named before ONNX Runtime
    # sees it.
    PolicyMetadata.from_onnx(args.onnx)
  with tempfile.TemporaryDirectory() as tmp:
    path = args.onnx or _untrained_unified_policy(Path(tmp), args.robot, args.robot_description)
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = args.threads
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    meta = PolicyMetadata.from_onnx(path)
    control_dt = meta.control.control_dt
    # A unified policy's switch: alternate both sides of it, so both branches are timed.
    switch = meta.switch
    sides = (switch.vx - SWITCH_PROBE, switch.vx + SWITCH_PROBE) if switch else None
    inp = sess.get_inputs()[0]
    obs = np.random.default_rng(0).standard_normal((1, inp.shape[1])).astype(np.float32)
    for _ in range(args.warmup):
      sess.run(None, {inp.name: obs})
    times = []
    for i in range(args.runs):
      if sides is not None:
        obs[0, switch.obs_index] = sides[i % 2]
      start = time.perf_counter()
      sess.run(None, {inp.name: obs})
      times.append(time.perf_counter() - start)
  us = np.array(times) * 1e6
  result = {
    "onnx": str(args.onnx) if args.onnx else f"untrained unified {args.robot} policy",
    "threads": args.threads,
    "median_us": float(statistics.median(us)),
    "p99_us": float(np.percentile(us, 99)),
    "max_us": float(us.max()),
    "obs_dim": int(inp.shape[1]),
    "switch": None if switch is None else switch.to_json(),
    "control_dt_s": control_dt,
    "budget_us": 1e6 * control_dt,
  }
  budget = f" (budget {1e3 * control_dt:.0f} ms at {1 / control_dt:.0f} Hz)"
  print(
    f"ONNX Runtime, {args.threads} thread(s), {args.runs} runs: median "
    f"{result['median_us']:.0f} us, p99 {result['p99_us']:.0f} us, max {result['max_us']:.0f} us "
    f"per control step{budget}"
  )
  if args.out is not None:
    args.out.write_text(json.dumps(result, indent=2) + "\n")
  return result
