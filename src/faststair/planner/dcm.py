"""Variable-height inverted pendulum (VHIP) DCM model of paper Sec. III-A-1/2.

With the CoM height z(t) = k t + z0 over a swing and a ~= 1 in Eq. (1), the DCM
relative to the stance foot evolves as xi(t) = xi(0) e^sigma(t), with the integrated
natural frequency sigma(t) = int_0^t sqrt(g / z(tau)) dtau.
"""

from __future__ import annotations

import math

import torch


def sigma(t: torch.Tensor, k: torch.Tensor, z0: float, gravity: float) -> torch.Tensor:
  """Integrated natural frequency sigma(t) = 2 sqrt(g) (sqrt(k t + z0) - sqrt(z0)) / k.

  Written as 2 sqrt(g) t / (sqrt(k t + z0) + sqrt(z0)) (multiply by the conjugate), which is
  the same number for k != 0, equals the k -> 0 limit t sqrt(g / z0) at k = 0 exactly, and
  never divides by k, so it has neither a NaN at k = 0 nor cancellation for small k.
  Broadcasts over t and k; requires k t + z0 > 0 (the CoM stays above the foot).
  """
  return 2.0 * math.sqrt(gravity) * t / (torch.sqrt(k * t + z0) + math.sqrt(z0))


def nominal_step(
  v_cmd: torch.Tensor, T: torch.Tensor, step_width: float, swing_left: torch.Tensor
) -> torch.Tensor:
  """Nominal stance-relative step [L_nom, W_nom] = [v_x T, v_y T + s l] ``[B, 2]``.

  s = +1 for a left swing (the left foot lands left of the right stance foot), -1 for a
  right swing: the paper's (-1)^i l with the leg index fixed to this convention.
  """
  s = swing_sign(swing_left, v_cmd.dtype)
  return torch.stack((v_cmd[:, 0] * T, v_cmd[:, 1] * T + s * step_width), dim=-1)


def nominal_offset(
  v_cmd: torch.Tensor,
  T: torch.Tensor,
  sigma_T: torch.Tensor,
  pelvis_width: float,
  swing_left: torch.Tensor,
) -> torch.Tensor:
  """Nominal DCM offset b_nom ``[B, 2]`` (stance-relative, at touch-down).

  b_nom = [L / (e^sigma(T) - 1),  v_y T / (e^sigma(T) - 1) - s l_p / (1 + e^sigma(T))].
  This is the two-step periodic solution of b_i = b_(i-1) e^sigma(T) - d_i for the steps
  d_i = [v_x T, v_y T + s_i l_p] with alternating s_i: the constant part solves
  b = b e^sigma - d, the alternating part c solves c = -c e^sigma - l_p. The sign of the
  l_p term puts the DCM between the feet (inward of the new foot). The paper's
  W / (1 - e^sigma) is read with W = v_y T, the velocity part of the step.
  """
  s = swing_sign(swing_left, v_cmd.dtype)
  e = torch.exp(sigma_T)
  bx = v_cmd[:, 0] * T / (e - 1.0)
  by = v_cmd[:, 1] * T / (e - 1.0) - s * pelvis_width / (1.0 + e)
  return torch.stack((bx, by), dim=-1)


def swing_sign(swing_left: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
  """s = +1 where the left foot swings, -1 where the right one does ``[B]``."""
  return swing_left.to(dtype) * 2.0 - 1.0


def offset_error_gain(alpha1: float, alpha2: float, sigma_T: float) -> float:
  """Per-step growth factor of a DCM-offset error under the (unconstrained) search.

  On flat ground the cost is minimised at u* = (a1 u_nom + a2 (xi_T - b_nom)) / (a1 + a2),
  so an offset error e at lift-off becomes e e^sigma(T) a1 / (a1 + a2) at touch-down.
  The stepping controller is stable iff this factor is below 1.
  """
  return math.exp(sigma_T) * alpha1 / (alpha1 + alpha2)
