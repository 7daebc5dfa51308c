"""`faststair bench planner` measures what it says, and its memory probe counts correctly."""

import json

import torch

from faststair.bench.memory import PeakTensorMemory
from faststair.bench.planner import BenchPlannerArgs, SerialQP, make_batch
from faststair.planner import PlannerCfg, plan_footholds


def test_peak_memory_counts_live_storages():
  x = torch.zeros(1000)
  with PeakTensorMemory().ignore(x) as mem:
    a = torch.ones(1000)  # 4000 B
    v = a[10:]  # a view: no new storage
    del a  # still alive through the view
    b = x + 1  # 4000 B, peak 8000
    del v, b
    c = torch.ones(250)  # 1000 B after both were freed
    y = x.reshape(10, 100)  # a view of an ignored input
  assert mem.peak_bytes == 8000
  assert mem.live_bytes == 1000
  del c, y


def test_serial_qp_agrees_with_the_search_on_flat_ground():
  cfg = PlannerCfg()
  batch = make_batch(cfg, 64, seed=3)
  batch.heights.zero_()
  serial = SerialQP(cfg).solve(batch, batch.heights.double().numpy())
  ours = plan_footholds(cfg, batch).xy.numpy()
  # Same problem, continuous vs on the grid: within half a cell on each axis.
  assert abs(serial - ours).max() <= cfg.resolution / 2 + 1e-4


def test_bench_writes_its_table(tmp_path, capsys):
  out = tmp_path / "bench.json"
  args = BenchPlannerArgs(batch_sizes=(1, 16), repeats=2, serial_envs=16, compile=False, out=out)
  result = args.run()
  saved = json.loads(out.read_text())
  assert saved["largest_batch"] == 16 and saved == json.loads(json.dumps(result))
  assert [r["num_envs"] for r in saved["rows"]] == [1, 16]
  assert all(r["p10_ms"] <= r["median_ms"] <= r["p90_ms"] for r in saved["rows"])
  # No [B, candidates, H, W] intermediates: the peak stays a few maps' worth.
  assert all(r["peak_over_map"] < 8 for r in saved["rows"])
  assert (
    saved["serial"]["stair_edge_straddle_fraction"] >= saved["batched_stair_edge_straddle_fraction"]
  )
  last = capsys.readouterr().out.strip().splitlines()[-2]
  assert last.startswith("ratio serial/batched at B=16:")
