"""Yaw-frame geometry: the one place a heading angle turns planar vectors.

The yaw frame (`_yaw`) of a body is the world frame turned by the body's heading psi about z:
its x axis is the body's x axis levelled, z stays vertical. A planar vector turns as

  p_w = R(psi) p_yaw,   R(psi) = [[cos psi, -sin psi], [sin psi, cos psi]],
  p_yaw = R(psi)^T p_w,

and the heading of a body with unit quaternion q = (w, x, y, z) (MuJoCo's and mjlab's wxyz) or
rotation matrix R is the angle of its x axis in the world's xy plane:

  psi = atan2(R_10, R_00) = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2)),

which is mjlab's ``heading_w`` and the yaw its ``ray_alignment="yaw"`` rays are turned by.

Every function takes torch tensors or numpy arrays (and Python floats where a scalar goes):
the mjlab-side code works in torch, the plain-MuJoCo sim2sim code in numpy, both through here.
Angles broadcast against the vectors' leading dimensions (``xy [..., 2]``, ``yaw [...]``).
"""

from __future__ import annotations

import sys

import numpy as np


def _lib(x):
  """torch for a tensor, numpy otherwise. Torch is looked up, not imported: a tensor exists
  only once torch is, and the numpy callers (sim2sim, the CLI's import) need not load it."""
  torch = sys.modules.get("torch")
  return torch if torch is not None and isinstance(x, torch.Tensor) else np


def _angle_like(yaw, like):
  """`yaw` as an array of `like`'s kind (a Python float with a tensor becomes a tensor)."""
  lib = _lib(like)
  if lib is not np and _lib(yaw) is np:
    return lib.as_tensor(yaw, dtype=like.dtype, device=like.device)
  return yaw


def yaw_to_world_xy(xy_yaw, yaw):
  """``R(yaw) xy``: yaw-frame planar vectors ``[..., 2]`` in the world (a 90 deg yaw maps
  (1, 0) to (0, 1)). Also the rotation of any planar vector by `yaw`."""
  lib = _lib(xy_yaw)
  yaw = _angle_like(yaw, xy_yaw)
  c, s = lib.cos(yaw), lib.sin(yaw)
  x, y = xy_yaw[..., 0], xy_yaw[..., 1]
  return lib.stack((c * x - s * y, s * x + c * y), -1)


rotate_xy = yaw_to_world_xy
"""``R(yaw) xy``: planar vectors ``[..., 2]`` turned by `yaw` about z."""


def world_to_yaw_xy(xy_w, yaw):
  """``R(yaw)^T xy``: world planar vectors ``[..., 2]`` in the yaw frame (the inverse of
  `yaw_to_world_xy`; a 90 deg yaw maps (0, 1) to (1, 0))."""
  lib = _lib(xy_w)
  yaw = _angle_like(yaw, xy_w)
  c, s = lib.cos(yaw), lib.sin(yaw)
  x, y = xy_w[..., 0], xy_w[..., 1]
  return lib.stack((c * x + s * y, -s * x + c * y), -1)


def yaw_of_quat(q_wxyz):
  """Heading ``[...]`` of unit quaternions ``[..., 4]`` (w, x, y, z):
  atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))."""
  lib = _lib(q_wxyz)
  w, x, y, z = (q_wxyz[..., n] for n in range(4))
  return lib.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def yaw_of_matrix(rot):
  """Heading ``[...]`` of rotation matrices ``[..., 3, 3]`` (body to world): atan2(R_10, R_00),
  the angle of the body's x axis levelled."""
  return _lib(rot).arctan2(rot[..., 1, 0], rot[..., 0, 0])


def quat_of_yaw(yaw):
  """Unit quaternion (w, x, y, z) ``[..., 4]`` of a pure rotation by `yaw` about z:
  (cos(yaw / 2), 0, 0, sin(yaw / 2)). A Python float gives a numpy ``[4]``."""
  lib = _lib(yaw)
  yaw = yaw if lib is not np else np.asarray(yaw, dtype=np.float64)
  half = yaw / 2
  zero = lib.zeros_like(half)
  return lib.stack((lib.cos(half), zero, zero, lib.sin(half)), -1)
