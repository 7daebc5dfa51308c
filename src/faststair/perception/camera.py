"""A depth camera as the robot carries it: pinhole model, the D435i's field of view and noise,
and back-projection of a depth image into world points (paper Sec. III-C).

Camera frame (OpenCV): x right, y down, z forward along the optical axis. Depth images hold
the z-depth (distance along the optical axis) in metres, as a RealSense reports it; invalid
pixels are NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch


@dataclass(kw_only=True, frozen=True)
class DepthCameraCfg:
  """Pinhole intrinsics, range and noise of a depth camera."""

  width: int = 106
  """Image width [px]: the D435i's 848 x 480 depth stream downsampled by 8, which still puts
  ~6 pixels on every 5 cm map cell at 1 m and costs a robot ~6 k rays per frame."""
  height: int = 60
  hfov_deg: float = 87.0
  """Horizontal field of view (D435i depth: 87 deg)."""
  vfov_deg: float = 58.0
  """Vertical field of view (D435i depth: 58 deg)."""
  min_depth: float = 0.28
  """Closer surfaces read invalid (D435i minimum z at 848 x 480) [m]."""
  max_depth: float = 3.0
  """Farther surfaces read invalid: stereo depth error grows with z^2 [m]."""
  noise_per_m2: float = 0.0036
  """Depth noise std per metre squared: sigma(z) = c z^2 with c = subpixel / (f baseline) =
  0.08 / (447 px * 0.050 m) for the D435i at 848 px (3.6 mm at 1 m, 14 mm at 2 m)."""
  edge_dropout: float = 0.5
  """Probability that a pixel on a depth discontinuity (a stair edge) reads invalid."""
  edge_jump: float = 0.05
  """A pixel is on a discontinuity when a neighbour's depth differs by more than this [m]."""
  random_dropout: float = 0.01
  """Probability that any pixel reads invalid."""

  @property
  def fx(self) -> float:
    return self.width / (2 * math.tan(math.radians(self.hfov_deg) / 2))

  @property
  def fy(self) -> float:
    return self.height / (2 * math.tan(math.radians(self.vfov_deg) / 2))

  @property
  def cx(self) -> float:
    return (self.width - 1) / 2

  @property
  def cy(self) -> float:
    return (self.height - 1) / 2


def pixel_rays(cfg: DepthCameraCfg, device=None) -> torch.Tensor:
  """Camera-frame ray per pixel scaled to unit z-depth, ``[h * w, 3]`` (row-major)."""
  v, u = torch.meshgrid(
    torch.arange(cfg.height, dtype=torch.float32, device=device),
    torch.arange(cfg.width, dtype=torch.float32, device=device),
    indexing="ij",
  )
  x = (u - cfg.cx) / cfg.fx
  y = (v - cfg.cy) / cfg.fy
  return torch.stack((x, y, torch.ones_like(x)), -1).reshape(-1, 3)


def backproject(
  depth: torch.Tensor, cfg: DepthCameraCfg, cam_pos_w: torch.Tensor, cam_rot_w: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
  """World points of a batch of depth images.

  Args:
    depth: z-depth ``[B, h, w]`` [m]; NaN, <= min_depth or >= max_depth pixels are invalid.
    cam_pos_w: camera origins ``[B, 3]``; cam_rot_w: camera-to-world rotations ``[B, 3, 3]``.

  Returns:
    points ``[B, h * w, 3]`` (p_w = R (z [x_n, y_n, 1]) + t) and their validity ``[B, h * w]``.
  """
  if depth.ndim != 3 or tuple(depth.shape[1:]) != (cfg.height, cfg.width):
    raise ValueError(
      f"backproject: depth must be [B, {cfg.height}, {cfg.width}], got {tuple(depth.shape)}"
    )
  b = depth.shape[0]
  if cam_pos_w.shape != (b, 3) or cam_rot_w.shape != (b, 3, 3):
    raise ValueError(
      f"backproject: cam_pos_w must be [{b}, 3] and cam_rot_w [{b}, 3, 3], got "
      f"{tuple(cam_pos_w.shape)} and {tuple(cam_rot_w.shape)}"
    )
  z = depth.reshape(b, -1)
  valid = torch.isfinite(z) & (z > cfg.min_depth) & (z < cfg.max_depth)
  p_cam = pixel_rays(cfg, depth.device)[None] * torch.nan_to_num(z, nan=0.0)[..., None]
  points = torch.einsum("bij,bnj->bni", cam_rot_w, p_cam) + cam_pos_w[:, None, :]
  return points, valid


def corrupt_depth(
  depth: torch.Tensor, cfg: DepthCameraCfg, generator: torch.Generator | None = None
) -> torch.Tensor:
  """The D435i's imperfections on an ideal depth image ``[B, h, w]``: depth-proportional noise
  sigma = c z^2, dropouts on depth discontinuities and at random, nothing beyond the range."""
  z = depth.clone()
  noise = torch.randn(z.shape, generator=generator, device=z.device) * cfg.noise_per_m2 * z.square()
  z = z + torch.nan_to_num(noise, nan=0.0)
  pad = torch.nn.functional.pad(depth[:, None], (1, 1, 1, 1), mode="replicate")[:, 0]
  jumps = torch.stack(
    [
      (
        pad[:, 1:-1, 1:-1] - pad[:, 1 + dy : pad.shape[1] - 1 + dy, 1 + dx : pad.shape[2] - 1 + dx]
      ).abs()
      for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1))
    ]
  ).amax(0)
  rand = torch.rand(z.shape, generator=generator, device=z.device)
  edge = torch.nan_to_num(jumps, nan=1e9) > cfg.edge_jump
  drop = (edge & (rand < cfg.edge_dropout)) | (
    torch.rand(z.shape, generator=generator, device=z.device) < cfg.random_dropout
  )
  out_of_range = ~((z > cfg.min_depth) & (z < cfg.max_depth))
  return torch.where(drop | out_of_range, torch.full_like(z, torch.nan), z)
