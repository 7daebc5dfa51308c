"""Swing-foot reference p_f^d (paper Sec. III-B-2): a Bezier curve through three keyframes.

Keyframes: the lift-off position p0, an apex A above the midpoint that clears the larger of
the lift-off and landing heights by a margin, and the landing target p2 = [u_T, h_z]. A
quadratic Bezier B(s) = (1-s)^2 p0 + 2 s (1-s) p1 + s^2 p2 passes through A at s = 1/2 when its
control point is p1 = 2 A - (p0 + p2) / 2; with A's planar part at the midpoint the planar
motion is then linear in s, and the height rises to (at least) the apex between the two.
"""

from __future__ import annotations

import torch


def swing_apex(lift_off: torch.Tensor, landing: torch.Tensor, clearance: float) -> torch.Tensor:
  """Apex A ``[B, 3]``: planar midpoint, height max(z_lift, z_land) + clearance."""
  apex = 0.5 * (lift_off + landing)
  apex[:, 2] = torch.maximum(lift_off[:, 2], landing[:, 2]) + clearance
  return apex


def bezier_swing(
  lift_off: torch.Tensor, landing: torch.Tensor, phase: torch.Tensor, clearance: float
) -> torch.Tensor:
  """Desired swing-foot position ``[B, 3]`` at swing phase s = t / T in [0, 1] ``[B]``.

  B(0) = lift-off, B(1/2) = apex, B(1) = landing. The phase is clipped to [0, 1].
  """
  s = phase.clamp(0.0, 1.0)[:, None]
  p1 = 2.0 * swing_apex(lift_off, landing, clearance) - 0.5 * (lift_off + landing)
  return (1 - s) ** 2 * lift_off + 2 * s * (1 - s) * p1 + s**2 * landing
