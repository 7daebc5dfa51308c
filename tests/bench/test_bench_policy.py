"""`faststair bench policy` on a fresh install: an untrained unified policy of the task's real
layout, both sides of its switch timed, the budget its own control period."""

from __future__ import annotations

import json

import pytest


def test_default_policy_is_the_unified_g1_policy_of_the_real_task(tmp_path, capsys):
  from faststair.bench.policy import BenchPolicyArgs

  res = BenchPolicyArgs(runs=20, warmup=2, out=tmp_path / "policy.json").run()
  assert res["onnx"] == "untrained unified g1 policy"
  assert res["control_dt_s"] == pytest.approx(0.02) and res["budget_us"] == pytest.approx(2e4)
  assert 0 < res["median_us"] <= res["p99_us"] <= res["max_us"]
  assert res["obs_dim"] == 1023 and res["switch"] == {"obs_index": 0, "vx": 0.8}
  assert json.loads((tmp_path / "policy.json").read_text()) == res
  assert "budget 20 ms at 50 Hz" in capsys.readouterr().out
