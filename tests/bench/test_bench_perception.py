"""`faststair bench perception`: the camera map along the 15 cm flight and after a turn."""

import json
import math


def test_bench_perception(tmp_path):
  from faststair.bench.perception import BenchPerceptionArgs

  out = tmp_path / "perception.json"
  res = BenchPerceptionArgs(speeds=(1.5,), out=out).run()
  run = res["speeds"]["1.5"]
  assert run["map_rmse_m"] < 0.05 and run["coverage"] > 0.5 and run["ms_per_frame"] > 0
  turn = res["turn"]
  assert (
    0 < turn["front_coverage_before"] <= 1 and math.isfinite(turn["lag_s"]) and turn["lag_s"] >= 0
  )
  assert json.loads(out.read_text()) == res
