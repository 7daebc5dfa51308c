"""The Bezier swing reference against hand-computed points."""

import torch

from faststair.planner.swing import bezier_swing, swing_apex


def test_keyframes_and_a_hand_computed_point():
  p0 = torch.tensor([[0.0, 0.1, 0.0]])
  p2 = torch.tensor([[0.4, 0.1, 0.17]])  # one 17 cm step up, 0.4 m ahead
  c = 0.08
  # Apex: midpoint (0.2, 0.1), height max(0, 0.17) + 0.08 = 0.25.
  torch.testing.assert_close(swing_apex(p0, p2, c), torch.tensor([[0.2, 0.1, 0.25]]))
  at = {s: bezier_swing(p0, p2, torch.tensor([s]), c)[0] for s in (0.0, 0.25, 0.5, 1.0)}
  torch.testing.assert_close(at[0.0], p0[0])
  torch.testing.assert_close(at[0.5], torch.tensor([0.2, 0.1, 0.25]))
  torch.testing.assert_close(at[1.0], p2[0])
  # p1 = 2 A - (p0 + p2)/2 = (0.2, 0.1, 0.5 - 0.085) = (0.2, 0.1, 0.415);
  # B(1/4) = 9/16 p0 + 6/16 p1 + 1/16 p2 -> x = 0.075 + 0.025 = 0.1,
  # z = 6/16 * 0.415 + 1/16 * 0.17 = 0.155625 + 0.010625 = 0.16625.
  torch.testing.assert_close(at[0.25], torch.tensor([0.1, 0.1, 0.16625]))


def test_clears_both_ends_and_clips_the_phase():
  p0 = torch.tensor([[0.0, 0.0, 0.3], [0.0, 0.0, 0.0]])
  p2 = torch.tensor([[0.3, 0.0, 0.13], [0.3, 0.0, -0.15]])  # two steps down
  s = torch.linspace(0, 1, 101)
  z = torch.stack([bezier_swing(p0, p2, s_.expand(2), 0.05)[:, 2] for s_ in s])  # [101, 2]
  assert (z.max(0).values >= torch.maximum(p0[:, 2], p2[:, 2]) + 0.05 - 1e-6).all()
  torch.testing.assert_close(
    bezier_swing(p0, p2, torch.tensor([1.7, -0.2]), 0.05), torch.stack((p2[0], p0[1]))
  )
