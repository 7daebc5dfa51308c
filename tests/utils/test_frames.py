"""The yaw-frame helpers against hand-computed rotations, in torch and numpy alike."""

import math

import numpy as np
import pytest
import torch

from faststair.utils.frames import (
  quat_of_yaw,
  rotate_xy,
  world_to_yaw_xy,
  yaw_of_matrix,
  yaw_of_quat,
  yaw_to_world_xy,
)


def test_a_quarter_turn_by_hand():
  # R(90 deg) = [[0, -1], [1, 0]]: (1, 0) -> (0, 1), (0, 1) -> (-1, 0).
  xy = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
  yaw = torch.full((2,), math.pi / 2)
  torch.testing.assert_close(yaw_to_world_xy(xy, yaw), torch.tensor([[0.0, 1.0], [-1.0, 0.0]]))
  # And back: a world (0, 1) is straight ahead, (1, 0) on the right, of a body facing +y.
  torch.testing.assert_close(world_to_yaw_xy(xy, yaw), torch.tensor([[0.0, -1.0], [1.0, 0.0]]))
  assert rotate_xy is yaw_to_world_xy


def test_thirty_degrees_by_hand_in_numpy():
  # cos 30 = sqrt(3)/2 = 0.8660254, sin 30 = 0.5:
  # (2, 1) -> (2 c - s, 2 s + c) = (1.2320508, 1.8660254).
  out = yaw_to_world_xy(np.array([2.0, 1.0]), math.radians(30))
  np.testing.assert_allclose(out, [1.2320508, 1.8660254], atol=1e-7)
  np.testing.assert_allclose(world_to_yaw_xy(out, math.radians(30)), [2.0, 1.0], atol=1e-12)


def test_broadcasts_one_grid_over_envs_and_keeps_dtype():
  grid = torch.tensor([[[1.0, 0.0], [0.0, 2.0]]])  # [1, 2, 2]: two cells
  yaw = torch.tensor([0.0, math.pi])[:, None, None]  # [B = 2, 1, 1]
  out = yaw_to_world_xy(grid, yaw)
  assert out.shape == (2, 1, 2, 2) and out.dtype == torch.float32
  torch.testing.assert_close(out[1, 0], torch.tensor([[-1.0, 0.0], [0.0, -2.0]]))
  # A Python float angle with a tensor is taken in the tensor's dtype.
  assert yaw_to_world_xy(grid.double(), 0.5).dtype == torch.float64


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, math.pi / 2])
def test_yaw_of_quat_and_matrix_invert_quat_of_yaw(yaw):
  q = quat_of_yaw(yaw)
  # (cos(yaw/2), 0, 0, sin(yaw/2)) by hand.
  np.testing.assert_allclose(q, [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
  assert yaw_of_quat(q) == pytest.approx(yaw)
  c, s = math.cos(yaw), math.sin(yaw)
  rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
  assert yaw_of_matrix(rot) == pytest.approx(yaw)
  qt = quat_of_yaw(torch.tensor([yaw], dtype=torch.float64))
  assert qt.shape == (1, 4)
  torch.testing.assert_close(yaw_of_quat(qt), torch.tensor([yaw], dtype=torch.float64))


def test_heading_of_a_tilted_body_is_its_x_axis_levelled():
  # Yaw 0.4 then pitch 0.3 about the body y axis: the x axis tilts, its heading stays 0.4.
  cy, sy, cp, sp = math.cos(0.4), math.sin(0.4), math.cos(0.3), math.sin(0.3)
  q = np.array(
    [
      math.cos(0.2) * math.cos(0.15),
      -math.sin(0.2) * math.sin(0.15),
      math.cos(0.2) * math.sin(0.15),
      math.sin(0.2) * math.cos(0.15),
    ]
  )  # q_yaw(0.4) * q_pitch(0.3)
  rot = np.array([[cy * cp, -sy, cy * sp], [sy * cp, cy, sy * sp], [-sp, 0.0, cp]])
  assert yaw_of_quat(q) == pytest.approx(0.4)
  assert yaw_of_matrix(rot) == pytest.approx(0.4)
