"""A humanoid's stance geometry measured off its model, for the planner and the base-height
reward: nothing here is typed in by hand.

`measure_stance` poses a floating-base model at a keyframe (base upright, joints at their
default angles), puts the soles on z = 0 and reads

- the base body's height over the soles (the initial state and the base-height target),
- the whole-body CoM height over the soles: z0 of the VHIP/DCM model (paper Eq. 1),
- the lateral distance between the two sole sites: l of W_nom and l_p of b_nom,
- the sole's extent (length along x, width along y): the union of the sole collision
  geoms' bounding boxes in the foot site's frame, the footprint of the steepness average.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from faststair.utils.errors import FastStairInputError


@dataclass(kw_only=True, frozen=True)
class Stance:
  """What `measure_stance` reads off a model [m]."""

  base_height: float
  """Base body origin over the lowest sole point."""
  com_height: float
  """Whole-body CoM over the lowest sole point (the planner's z0)."""
  step_width: float
  """Lateral distance between the left and right sole sites."""
  foot_size: tuple[float, float]
  """Sole (length along the foot's x, width along its y)."""


def joint_qpos(model: mujoco.MjModel, joint_pos: Mapping[str, float]) -> np.ndarray:
  """``model.qpos0`` with the hinge/slide joints matching a regex key of `joint_pos` set to its
  value (first matching key wins, as in mjlab's ``InitialStateCfg.joint_pos``)."""
  qpos = model.qpos0.copy()
  patterns = [(re.compile(k), v) for k, v in joint_pos.items()]
  for j in range(model.njnt):
    if model.jnt_type[j] not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
      continue
    name = model.joint(j).name
    for pattern, value in patterns:
      if pattern.fullmatch(name):
        qpos[model.jnt_qposadr[j]] = value
        break
  return qpos


def _sole_corners_w(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
  """The 8 corners of a geom's local bounding box, in the world frame ``[8, 3]``."""
  center, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
  signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
  local = center + signs * half
  rot = data.geom_xmat[geom].reshape(3, 3)
  return data.geom_xpos[geom] + local @ rot.T


def measure_stance(
  model: mujoco.MjModel,
  joint_pos: Mapping[str, float],
  *,
  base_body: str,
  foot_sites: tuple[str, str],
  sole_geoms: Sequence[str],
) -> Stance:
  """Measure `model` (free-floating base) standing upright at `joint_pos` (see module)."""
  if model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
    # The model is a robot description (Oli's is the user's copy): its fault, not a bug.
    raise FastStairInputError(
      "measure_stance needs a model whose first joint is the free base joint"
    )
  data = mujoco.MjData(model)
  data.qpos[:] = joint_qpos(model, joint_pos)
  data.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
  mujoco.mj_kinematics(model, data)
  mujoco.mj_comPos(model, data)
  ids = [model.geom(name).id for name in sole_geoms]
  corners_w = np.concatenate([_sole_corners_w(model, data, g) for g in ids])
  sole_z = corners_w[:, 2].min()
  base = model.body(base_body).id
  root = int(model.body_rootid[base])
  left, right = (data.site_xpos[model.site(s).id] for s in foot_sites)
  # Sole extent in the left foot site's frame, over the geoms on that foot's body.
  site = model.site(foot_sites[0]).id
  foot_body = model.site_bodyid[site]
  on_left = [g for g in ids if model.geom_bodyid[g] == foot_body]
  if not on_left:
    raise FastStairInputError(
      f"none of the sole geoms {list(sole_geoms)} is on {foot_sites[0]}'s body"
    )
  pts_w = np.concatenate([_sole_corners_w(model, data, g) for g in on_left])
  pts_site = (pts_w - data.site_xpos[site]) @ data.site_xmat[site].reshape(3, 3)
  extent = pts_site.max(axis=0) - pts_site.min(axis=0)
  return Stance(
    base_height=float(data.xpos[base][2] - sole_z),
    com_height=float(data.subtree_com[root][2] - sole_z),
    step_width=float(abs(left[1] - right[1])),
    foot_size=(float(extent[0]), float(extent[1])),
  )
