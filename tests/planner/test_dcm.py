"""The VHIP/DCM formulas against hand-computed numbers (paper Sec. III-A-1/2)."""

import math

import pytest
import torch

from faststair.planner import nominal_offset, nominal_step, offset_error_gain, sigma

G, Z0 = 9.81, 0.67


def test_sigma_hand_computed():
  t = torch.tensor([0.4, 0.4, 0.3])
  k = torch.tensor([0.0, 0.5, -0.5])
  # k = 0: t sqrt(g / z0) = 0.4 * sqrt(14.6418) = 0.4 * 3.82646 = 1.530584.
  # k = 0.5: 2 sqrt(9.81) (sqrt(0.87) - sqrt(0.67)) / 0.5 = 6.264184 * 0.114204 / 0.5 = 1.430773.
  # k = -0.5, t = 0.3: 2 sqrt(9.81) (sqrt(0.52) - sqrt(0.67)) / -0.5 = 1.220577.
  expected = torch.tensor([1.530584, 1.430773, 1.220577])
  torch.testing.assert_close(sigma(t, k, Z0, G), expected, atol=2e-6, rtol=0)


@pytest.mark.parametrize("k", [1e-3, 1e-6, 1e-9, -1e-7, 0.0])
def test_sigma_small_k_is_continuous_and_precise(k):
  t = torch.tensor([0.45])
  got = sigma(t, torch.tensor([k]), Z0, G)
  # float64 reference: the original formula where it is well conditioned, the limit at 0.
  if abs(k) > 1e-5:
    ref = 2 * math.sqrt(G) * (math.sqrt(k * 0.45 + Z0) - math.sqrt(Z0)) / k
  else:
    ref = 0.45 * math.sqrt(G / Z0) * (1 - k * 0.45 / (4 * Z0))  # first-order Taylor in k
  assert torch.isfinite(got).all()
  assert abs(got.item() - ref) < 1e-6 * ref


def test_sigma_at_zero_time_is_zero():
  assert sigma(torch.zeros(3), torch.tensor([-1.0, 0.0, 1.0]), Z0, G).abs().max() == 0


def test_nominal_step_signs():
  v = torch.tensor([[1.0, 0.2], [1.0, 0.2]])
  T = torch.tensor([0.4, 0.4])
  left = torch.tensor([True, False])
  # L = v_x T = 0.4; W = v_y T +/- l = 0.08 +/- 0.24.
  torch.testing.assert_close(
    nominal_step(v, T, 0.24, left), torch.tensor([[0.4, 0.32], [0.4, -0.16]])
  )


def test_nominal_offset_hand_computed():
  v = torch.tensor([[1.0, 0.2], [1.0, 0.2]])
  T = torch.tensor([0.4, 0.4])
  s = torch.tensor([1.5, 1.5])  # e^1.5 = 4.481689
  left = torch.tensor([True, False])
  # b_x = 0.4 / 3.481689 = 0.114887; b_y = 0.08 / 3.481689 -/+ 0.24 / 5.481689
  #     = 0.022977 -/+ 0.043782.
  expected = torch.tensor([[0.114887, -0.020805], [0.114887, 0.066759]])
  torch.testing.assert_close(nominal_offset(v, T, s, 0.24, left), expected, atol=2e-6, rtol=0)


@pytest.mark.parametrize("vy", [0.0, 0.25, -0.3])
def test_nominal_offset_is_the_two_step_periodic_solution(vy):
  """b_nom(right) = b_nom(left) e^sigma - d_right and vice versa, d = [v_x T, v_y T +/- l]."""
  v = torch.tensor([[0.8, vy]])
  T = torch.tensor([0.42])
  s_T = sigma(T, torch.tensor([0.3]), Z0, G)
  e = torch.exp(s_T)
  lp = 0.24
  b = {side: nominal_offset(v, T, s_T, lp, torch.tensor([side])) for side in (True, False)}
  d = {side: nominal_step(v, T, lp, torch.tensor([side])) for side in (True, False)}
  torch.testing.assert_close(b[True] * e - d[False], b[False])
  torch.testing.assert_close(b[False] * e - d[True], b[True])
  # The opposite sign convention of the l_p term is not periodic: the sign is not arbitrary.
  flipped = b[True].clone()
  flipped[:, 1] = vy * T / (e - 1) + lp / (1 + e)
  assert (flipped * e - d[False] - b[False]).abs().max() > 0.1


def test_nominal_offset_puts_the_dcm_between_the_feet():
  v = torch.zeros(2, 2)
  T = torch.tensor([0.4, 0.4])
  s_T = sigma(T, torch.zeros(2), Z0, G)
  b = nominal_offset(v, T, s_T, 0.24, torch.tensor([True, False]))
  # After a left swing the DCM ends right of the new (left) foot, within the stance width.
  assert -0.24 < b[0, 1] < 0 and 0 < b[1, 1] < 0.24


def test_offset_error_gain():
  # e^1.5 * 1 / (1 + 10) = 4.481689 / 11 = 0.407426.
  assert offset_error_gain(1.0, 10.0, 1.5) == pytest.approx(0.407426, abs=1e-6)
  assert offset_error_gain(1.0, 1.0, 1.5) > 1  # equal weights: an unstable stepping rule
