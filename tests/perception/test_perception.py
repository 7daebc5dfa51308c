"""Depth to elevation map: back-projection of known geometry, fusion memory, dropouts."""

import math

import mujoco
import numpy as np
import torch

from faststair.perception import DepthCameraCfg, DepthMapFusion, backproject, corrupt_depth
from faststair.planner import PlannerCfg, cell_index, centre_cell
from faststair.sim2sim.camera import look_rotation, render_depth

CAM = DepthCameraCfg()


def scene_with_step(step_x=1.0, rise=0.17):
  spec = mujoco.MjSpec()
  spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1])
  spec.worldbody.add_geom(
    type=mujoco.mjtGeom.mjGEOM_BOX, pos=[step_x + 1.0, 0, rise / 2], size=[1.0, 2.0, rise / 2]
  )
  model = spec.compile()
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  return model, data


PITCH = math.radians(50)


def frame(model, data, pos, pitch=PITCH, yaw=0.0):
  rot = look_rotation(pitch, yaw)
  depth = render_depth(model, data, CAM, np.array(pos), rot)
  return (
    torch.tensor(depth, dtype=torch.float32)[None],
    torch.tensor([pos], dtype=torch.float32),
    torch.tensor(rot, dtype=torch.float32)[None],
  )


def test_backprojection_of_a_plane_and_a_step():
  model, data = scene_with_step()
  depth, pos, rot = frame(model, data, [0.0, 0.0, 1.2])
  points, valid = backproject(depth, CAM, pos, rot)
  p, v = points[0][valid[0]], valid[0]
  assert v.float().mean() > 0.8
  floor = p[:, 0] < 0.99
  top = p[:, 0] > 1.01
  # Heights within a centimetre of the plane (0) and of the step's tread (0.17).
  assert (p[floor & (p[:, 2] < 0.08), 2].abs() < 0.01).all()
  assert (p[top & (p[:, 2] > 0.08), 2] - 0.17).abs().max() < 0.01
  assert (top & (p[:, 2] > 0.08)).sum() > 100 and (floor & (p[:, 2] < 0.08)).sum() > 100


def test_hand_computed_pixel():
  cfg = DepthCameraCfg(width=3, height=3, hfov_deg=90.0, vfov_deg=90.0)
  # fx = 3 / (2 tan 45) = 1.5, cx = 1; pixel (u=2, v=1) at depth 2: x = (2-1)/1.5*2 = 1.3333.
  depth = torch.full((1, 3, 3), 2.0)
  pts, valid = backproject(depth, cfg, torch.zeros(1, 3), torch.eye(3)[None])
  torch.testing.assert_close(pts[0, 1 * 3 + 2], torch.tensor([4 / 3, 0.0, 2.0]))
  assert valid.all()


def test_fusion_remembers_cells_that_left_the_view_and_forgets_them_later():
  model, data = scene_with_step(step_x=0.6)
  planner = PlannerCfg()
  mapper = DepthMapFusion(planner, 1, max_age_s=1.0)
  depth, pos, rot = frame(model, data, [0.0, 0.0, 1.2])
  points, valid = backproject(depth, CAM, pos, rot)
  base = torch.tensor([[0.0, 0.0, 0.75]])
  first = mapper.update(points, valid, base, torch.zeros(1), time=0.0)
  # Cell 0.8 m ahead (on the tread, 17 cm) is seen; the cell under the base is not (fov).
  ahead = cell_index(planner, torch.tensor([0.8, 0.0]))
  assert abs(float(first[0][ahead]) - 0.17) < 0.01
  assert torch.isnan(first[0][centre_cell(planner)])
  # The robot walks 0.5 m on and the camera sees nothing: the tread is now 0.3 m ahead and
  # still known, from memory.
  none = torch.zeros_like(valid)
  base2 = torch.tensor([[0.5, 0.0, 0.75]])
  second = mapper.update(points, none, base2, torch.zeros(1), time=0.5)
  assert abs(float(second[0][cell_index(planner, torch.tensor([0.3, 0.0]))]) - 0.17) < 0.01
  # Past max_age the memory is gone: NaN, never a made-up 0.
  third = mapper.update(points, none, base2, torch.zeros(1), time=1.6)
  assert torch.isnan(third).all()


def test_all_dropout_frames_leave_nan():
  mapper = DepthMapFusion(PlannerCfg(), 2)
  points = torch.zeros(2, 50, 3)
  out = mapper.update(
    points, torch.zeros(2, 50, dtype=torch.bool), torch.zeros(2, 3), torch.zeros(2), 0.0
  )
  assert out.shape == (2, 37, 25) and torch.isnan(out).all()
  corrupted = corrupt_depth(torch.full((1, CAM.height, CAM.width), 5.0), CAM)  # beyond range
  assert torch.isnan(corrupted).all()


def test_noise_grows_with_depth():
  g = torch.Generator().manual_seed(0)
  cfg = DepthCameraCfg(edge_dropout=0.0, random_dropout=0.0)
  near = corrupt_depth(torch.full((1, cfg.height, cfg.width), 1.0), cfg, g) - 1.0
  far = corrupt_depth(torch.full((1, cfg.height, cfg.width), 2.5), cfg, g) - 2.5
  assert abs(near.std().item() - 0.0036) < 0.0005
  assert abs(far.std().item() - 0.0036 * 6.25) < 0.003
