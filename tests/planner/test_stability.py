"""Stepping on the planner's footholds keeps a LIP's DCM offset periodic and bounded."""

import pytest
import torch

from faststair.planner import PlannerCfg, PlannerInputs, offset_error_gain, plan_footholds, sigma
from faststair.planner.dcm import nominal_offset


def rollout(cfg: PlannerCfg, v: tuple[float, float], T: float, steps: int, xi0_err: float):
  """Flat-ground DCM rollout from an offset error `xi0_err` [m] on both axes.

  The error must stay small enough for its correction, ~xi0_err e^sigma(T), to fit in the
  window (the capturable set of the search); larger ones are clipped and diverge.

  Flat-ground DCM rollout: each step, plan at lift-off, then xi_T = p + (xi - p) e^sigma(T).

  Positions are re-expressed each step relative to the new stance foot, which is where the
  map frame sits on flat ground up to a shift that does not change the problem.
  """
  heights = torch.zeros(1, *cfg.map_shape)
  Tt = torch.tensor([T])
  zero = torch.zeros(1)
  e = torch.exp(sigma(Tt, zero, cfg.z0, cfg.gravity))
  swing_left = torch.tensor([True])
  stance = torch.tensor([[0.0, -cfg.step_width / 2]])
  xi = stance + nominal_offset(
    torch.tensor([v]), Tt, sigma(Tt, zero, cfg.z0, cfg.gravity), cfg.pelvis_width, ~swing_left
  )
  xi = xi + xi0_err
  offsets, steps_taken = [], []
  for _ in range(steps):
    inputs = PlannerInputs(heights, xi, stance, zero, Tt, zero, torch.tensor([v]), swing_left)
    out = plan_footholds(cfg, inputs)
    xi_T = stance + (xi - stance) * e[:, None]
    steps_taken.append(out.xy - stance)
    offsets.append((xi_T - out.xy)[0])
    # New stance at the origin's side: shift so the new stance foot sits at y = +/- l/2.
    shift = out.xy - torch.tensor([[0.0, cfg.step_width / 2 * (1 if bool(swing_left) else -1)]])
    stance, xi, swing_left = out.xy - shift, xi_T - shift, ~swing_left
  return torch.stack(offsets), torch.cat(steps_taken)


@pytest.mark.parametrize("v", [(0.0, 0.0), (0.6, 0.0), (1.0, 0.2), (-0.3, -0.2)])
def test_offset_is_periodic_and_bounded(v):
  cfg = PlannerCfg()
  T = 0.4
  sig = sigma(torch.tensor([T]), torch.zeros(1), cfg.z0, cfg.gravity).item()
  assert offset_error_gain(*cfg.alpha[:2], sig) < 1
  offsets, steps = rollout(cfg, v, T, steps=40, xi0_err=0.03)
  # Bounded: the initial 3 cm error decays instead of growing like e^(sigma T) per step.
  assert offsets.abs().max() < 0.4
  # Periodic with period two (left/right) to within the grid's rounding.
  tail = offsets[-10:]
  assert (tail[2:] - tail[:-2]).abs().max() <= 2 * cfg.resolution
  # It walks at the commanded speed up to the grid: the mean step is v T within one cell
  # (a grid step that keeps the offset inside the cost's dead band is a fixed point too).
  assert steps[-20:, 0].mean().item() == pytest.approx(v[0] * T, abs=cfg.resolution)
  assert steps[-20:, 1].mean().item() == pytest.approx(v[1] * T, abs=cfg.resolution)
  # And the feet alternate sides around the path.
  assert (steps[-20:, 1][0::2] * steps[-20:, 1][1::2] < 0).all()


def test_unstable_weights_diverge():
  """With a1 = a2 the gain e^sigma / 2 exceeds 1: the same rollout leaves the map."""
  cfg = PlannerCfg(alpha=(1.0, 1.0, 3.0))
  offsets, _ = rollout(cfg, (0.6, 0.0), 0.4, steps=12, xi0_err=0.03)
  assert offsets.abs().max() > 0.4
