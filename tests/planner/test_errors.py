"""Bad input gets a ValueError naming the argument and the shapes or values."""

from dataclasses import replace

import pytest
import torch

from faststair.planner import PlannerCfg, plan_footholds


@pytest.fixture
def args(cfg, rng, make_state):
  return make_state(cfg, torch.zeros(4, *cfg.map_shape), rng)


def call(cfg, s, **over):
  return plan_footholds(cfg, replace(s, **over))


def test_wrong_map_shape(cfg, args):
  with pytest.raises(
    ValueError, match=r"heights must be \[B, H, W\] = \[B, 37, 25\].*\(4, 25, 37\)"
  ):
    call(cfg, args, heights=torch.zeros(4, 25, 37))


def test_mismatched_batch(cfg, args):
  with pytest.raises(ValueError, match=r"xi must have shape \[4, 2\].*got \[3, 2\]"):
    call(cfg, args, xi=torch.zeros(3, 2))
  with pytest.raises(ValueError, match=r"T must have shape \[4\].*got \[4, 1\]"):
    call(cfg, args, T=torch.ones(4, 1))


@pytest.mark.parametrize(
  "name, bad, msg",
  [
    ("T", torch.tensor([0.4, 0.0, 0.4, 0.4]), r"T must be finite and > 0; environment 1 has T=0.0"),
    ("t", torch.tensor([0.0, 0.0, 0.9, 0.0]), r"t must be finite with 0 <= t <= T; environment 2"),
    ("t", torch.tensor([0.0, -0.1, 0.0, 0.0]), r"t must be finite with 0 <= t <= T; environment 1"),
    ("k", torch.tensor([0.0, 0.0, 0.0, -5.0]), r"k must be finite with k T \+ z0 > 0"),
    (
      "xi",
      torch.tensor([[0.0, 0.0]] * 3 + [[float("nan"), 0.0]]),
      r"xi must be finite; environment 3",
    ),
    ("v_cmd", torch.tensor([[0.0, float("inf")]] * 4), r"v_cmd must be finite; environment 0"),
  ],
)
def test_bad_values(cfg, args, name, bad, msg):
  if name == "t":
    args.T[:] = 0.4
  with pytest.raises(ValueError, match=msg):
    call(cfg, args, **{name: bad})


def test_swing_left_must_be_bool(cfg, args):
  with pytest.raises(ValueError, match="swing_left must be a bool tensor"):
    call(cfg, args, swing_left=torch.ones(4))


def test_not_a_tensor(cfg, args):
  with pytest.raises(TypeError, match="stance must be a torch.Tensor, got list"):
    call(cfg, args, stance=[[0.0, 0.0]] * 4)


def test_inputs_must_be_planner_inputs(cfg, args):
  with pytest.raises(TypeError, match="inputs must be a PlannerInputs, got Tensor"):
    plan_footholds(cfg, args.heights)


@pytest.mark.parametrize(
  "kw, msg",
  [
    (dict(z0=0.0), r"z0 must be > 0, got 0.0"),
    (
      dict(window=(2.0, 0.6)),
      r"window \(2.0, 0.6\) is larger than PlannerCfg.map_size \(1.8, 1.2\)",
    ),
    (dict(resolution=-0.05), r"resolution must be > 0"),
    (dict(alpha=(1.0, 1.0)), r"alpha must be three weights"),
  ],
)
def test_bad_config(kw, msg):
  with pytest.raises(ValueError, match=msg):
    PlannerCfg(**kw)
