"""The stage table mirrors the paper's Table I and Sec. III-B/IV-B."""

import pytest

from faststair.tasks.stages import STAGE_SPECS, TABLE_I, stage_spec


def test_table_i_rows_as_printed_in_the_paper():
  assert TABLE_I["track_linear_velocity"] == (1.0, 1.35, 1.1)
  assert TABLE_I["foothold"] == (0.6, 0.5, 0.4)
  assert TABLE_I["feet_stumble"] == (-1.5, -1.5, -2.0)
  assert TABLE_I["torque_rate_l2"] == (-1.5e-7, -2e-8, -2e-8)
  assert len(TABLE_I) == 11


def test_stage_weights_and_bands():
  pre, low, high, lora = (stage_spec(s) for s in ("pretrain", "expert-low", "expert-high", "lora"))
  # Post-training raises velocity tracking and lowers the foothold weight (Sec. III-B-5).
  assert low.weights()["track_linear_velocity"] > pre.weights()["track_linear_velocity"]
  assert low.weights()["foothold"] < pre.weights()["foothold"]
  assert low.weights() == high.weights()
  assert (low.lin_vel_x, high.lin_vel_x, lora.lin_vel_x) == ((-0.3, 0.8), (0.8, 1.6), (-0.3, 1.6))
  assert lora.init_from == ("expert-low", "expert-high") and pre.init_from == ()
  assert set(STAGE_SPECS) == {
    "pretrain",
    "expert-low",
    "expert-high",
    "lora",
    "baseline",
    "pretrained",
  }


def test_baselines_as_in_sec_iv_e():
  base, pre = stage_spec("baseline"), stage_spec("pretrained")
  assert base.weights()["foothold"] == 0.0 and pre.weights()["foothold"] == 0.6
  assert base.double_actor and pre.double_actor
  assert base.lin_vel_x == pre.lin_vel_x == (-0.3, 1.6)


def test_unknown_stage_lists_the_stages():
  with pytest.raises(ValueError, match=r"unknown stage 'expert'; the stages are \['pretrain'"):
    stage_spec("expert")
