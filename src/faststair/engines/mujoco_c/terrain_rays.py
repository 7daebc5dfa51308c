"""Vertical ray casts against the static terrain, exactly and in batch, without a BVH.

The map scan (`faststair.tasks.mdp.sensors.MapScanSensor`) casts 37 x 25 vertical rays per env
down onto the terrain (geom group 0). mjlab casts them through MuJoCo Warp's BVH; on a CPU that
is one thread for every ray of every env (0.4 ms per env), and `mj_ray` from Python is 925 calls
per env. The terrain is static, so a vertical ray's hit is a function of (x, y) alone:

- an axis-aligned box is hit on its top face, z = z_c + h_z, wherever |x - x_c| <= h_x and
  |y - y_c| <= h_y;
- a height field (size (r_x, r_y, e_z, b), data d in [0, 1] on an nrow x ncol grid) is hit on
  MuJoCo's triangulation: cell (r, c) is split along its (c, r)-(c+1, r+1) diagonal, so at
  fractional cell coordinates (u, v), z = z_c + e_z * (d00 + u (d10 - d00) + v (d11 - d10))
  for u >= v and z_c + e_z * (d00 + v (d01 - d00) + u (d11 - d01)) otherwise (the two triangles
  of `mujoco_warp`'s `ray_hfield`, and of MuJoCo's `mj_rayHfield`);
- a box turned about z by any yaw, or an upright cylinder, is hit on its top face wherever
  (x, y) lies inside its footprint: |R_yaw^T (p - c)| <= (h_x, h_y) componentwise, or
  |p - c| <= r (the sim-to-sim tower's slabs and column);
- the first hit from above is the highest surface over (x, y).

A ray starting inside the terrain is answered as MuJoCo Warp answers it: inside a box, the box's
bottom face (normal -z); under a height field's surface, its base plane at the geom's z (normal
+z). A point exactly on an edge shared by two boxes takes the box on its +x/+y side (measure
zero; MuJoCo Warp takes the higher).

The box tops are rasterised once onto the grid of their own edges (every distinct x and y edge
coordinate), which is exact: inside one cell of that grid every box either covers all of it or
none of it. A query is two `searchsorted` and a gather; points over a height field add its
triangle height. The turned boxes and cylinders (none on the training terrain) are tested
against every query point, ``[points, solids]`` in blocks of `SOLID_BLOCK` pairs: fine for
one scene's few dozen, the reason the axis-aligned boxes are rasterised instead.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_HFIELD = int(mujoco.mjtGeom.mjGEOM_HFIELD)
_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
SOLID_BLOCK = 1 << 22
"""Most point-solid pairs tested at once (the largest intermediate, the offsets ``[pairs, 2]``
in float32, is 32 MiB)."""
DTYPE = torch.float32
"""The casts' arithmetic and tables: float32, as MuJoCo Warp's ray kernels and mjlab's ray
buffers (hits within a float32 ulp of a float64 cast, 7.6 um at 100 m from the origin)."""
_NP_DTYPE = np.float32


class StaticTerrainCaster:
  """Exact vertical ray casts onto the static geoms of `groups` in a compiled model.

  Built once from `model` and a `data` after `mj_forward` (for the geoms' world poses). Every
  geom of those groups must sit on a static body (welded to the world) and be upright: a box
  turned about z only, a cylinder standing on its axis, or an axis-aligned height field;
  anything else is a `ValueError` naming the geom, since a vertical-ray table would then be
  wrong.
  """

  def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, groups: tuple[int, ...]):
    # As MuJoCo Warp's ray: groups above 5 count as 5, and invisible geoms (alpha 0, of the geom
    # or its material) are not hit.
    alpha = model.geom_rgba[:, 3].copy()
    has_mat = model.geom_matid >= 0
    alpha[has_mat] = np.minimum(alpha[has_mat], model.mat_rgba[model.geom_matid[has_mat], 3])
    geoms = np.flatnonzero(np.isin(np.minimum(model.geom_group, 5), groups) & (alpha > 0))
    if len(geoms) == 0:
      raise ValueError(f"no geom in groups {groups} to cast rays onto")
    moving = geoms[model.body_weldid[model.geom_bodyid[geoms]] != 0]
    if len(moving):
      raise ValueError(
        f"the MuJoCo C engine casts vertical rays onto static terrain only; geom "
        f"{model.geom(int(moving[0])).name!r} of groups {groups} is on a moving body"
      )
    boxes, hfields, solids = [], [], []
    for g in geoms:
      kind, name = int(model.geom_type[g]), model.geom(int(g)).name or f"#{g}"
      rot = data.geom_xmat[g].reshape(3, 3)
      tilted = abs(rot[2, 2] - 1.0) > 1e-9
      if (
        kind not in (_BOX, _HFIELD, _CYLINDER)
        or tilted
        or (kind == _HFIELD and abs(rot[0, 0] - 1.0) > 1e-9)
      ):
        raise ValueError(
          f"the MuJoCo C engine's terrain rays need upright boxes and cylinders and axis-aligned "
          f"height fields; geom {name!r} is a "
          f"{mujoco.mjtGeom(kind).name.removeprefix('mjGEOM_').lower()} with rotation "
          f"{rot.round(3).tolist()}"
        )
      if kind == _HFIELD:
        hfields.append(g)
      elif kind == _BOX and abs(rot[0, 0] * rot[0, 1]) <= 1e-9:  # turned by k * 90 deg
        boxes.append((g, np.abs(rot) @ model.geom_size[g]))
      else:
        solids.append(g)
    self._build_hfields(model, data, hfields)
    self._build_raster(model, data, boxes)
    self._build_solids(model, data, solids)

  def _build_solids(self, model, data, ids: list[int]) -> None:
    """The turned boxes and the cylinders ``[K]``: centre, the box's x axis (cos, sin of its
    yaw), half extents in its own frame (a cylinder's radius twice), top and bottom z, and
    whether it is a cylinder."""
    ids_np = np.array(ids, dtype=int)
    pos, size = data.geom_xpos[ids_np], model.geom_size[ids_np]
    cyl = model.geom_type[ids_np] == _CYLINDER
    axis = data.geom_xmat[ids_np].reshape(-1, 3, 3)[:, :2, 0]  # the geom's x axis in world xy
    half_z = np.where(cyl, size[:, 1], size[:, 2])
    half_xy = np.where(cyl[:, None], size[:, [0, 0]], size[:, :2])

    def t(a: np.ndarray) -> torch.Tensor:
      return torch.from_numpy(np.ascontiguousarray(a, dtype=_NP_DTYPE))

    self._solid_ids = torch.from_numpy(ids_np.astype(np.int32))
    self._solid_c, self._solid_axis, self._solid_half = t(pos[:, :2]), t(axis), t(half_xy)
    self._solid_top, self._solid_bottom = t(pos[:, 2] + half_z), t(pos[:, 2] - half_z)
    self._solid_cyl = torch.from_numpy(cyl)

  def _solids(self, xy, z, floor, geom, normal) -> None:
    """Raise `z` to the highest turned box or cylinder top over each point where that is
    higher (in place; its normal +z). In blocks of points, so the ``[points, solids]`` tests
    stay within `SOLID_BLOCK` elements however many rays a terrain of solids gets."""
    step = max(1, SOLID_BLOCK // len(self._solid_ids))
    for start in range(0, len(xy), step):
      rows = slice(start, start + step)
      top, k = self._solid_tops(xy[rows])
      higher = top > z[rows]
      idx = torch.arange(start, start + len(top))[higher]
      z[idx], floor[idx] = top[higher], self._solid_bottom[k[higher]]
      geom[idx] = self._solid_ids[k[higher]]
      normal[idx] = normal.new_tensor((0.0, 0.0, 1.0))

  def _solid_tops(self, xy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The highest solid top over each point ``[N]`` (-inf where none) and which solid."""
    d = xy[:, None, :] - self._solid_c  # [N, K, 2]
    c, s = self._solid_axis[:, 0], self._solid_axis[:, 1]
    lx, ly = c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]  # R_yaw^T d
    hx, hy = self._solid_half[:, 0], self._solid_half[:, 1]
    in_box = (lx.abs() <= hx) & (ly.abs() <= hy)
    in_cyl = d.square().sum(-1) <= hx.square()
    inside = torch.where(self._solid_cyl, in_cyl, in_box)
    return torch.where(inside, self._solid_top, -torch.inf).max(dim=1)

  def _build_raster(self, model, data, boxes) -> None:
    """The box tops (and which height field covers a cell) on the grid of every box and height
    field edge: ``top``, ``bottom``, ``top_geom``, ``hf_index`` ``[len(xs) - 1, len(ys) - 1]``."""
    ids = np.array([g for g, _ in boxes], dtype=int)
    half = np.stack([h for _, h in boxes]) if boxes else np.zeros((0, 3))  # world half extents
    pos = data.geom_xpos[ids]
    # The faces in float32 before the edges are collected: a table cell is then exactly the
    # set of float32 points one box covers (two edges one float32 ulp apart are one edge).
    lo, hi = (pos - half).astype(_NP_DTYPE), (pos + half).astype(_NP_DTYPE)
    hf_pos, hf_half = self.hf_pos.numpy(), self.hf_half.numpy()
    hf_lo, hf_hi = hf_pos[:, :2] - hf_half, hf_pos[:, :2] + hf_half
    xs = np.unique(np.r_[lo[:, 0], hi[:, 0], hf_lo[:, 0], hf_hi[:, 0]])
    ys = np.unique(np.r_[lo[:, 1], hi[:, 1], hf_lo[:, 1], hf_hi[:, 1]])
    if len(xs) < 2 or len(ys) < 2:  # no axis-aligned box or height field: one empty cell
      xs = ys = np.zeros(2, dtype=_NP_DTYPE)
    top = np.full((len(xs) - 1, len(ys) - 1), -np.inf, dtype=_NP_DTYPE)
    bottom = np.full(top.shape, -np.inf, dtype=_NP_DTYPE)
    top_geom = np.full(top.shape, -1, dtype=np.int32)
    for k in np.argsort(hi[:, 2]):  # ascending tops: the highest box covering a cell wins
      i0, i1 = np.searchsorted(xs, [lo[k, 0], hi[k, 0]])
      j0, j1 = np.searchsorted(ys, [lo[k, 1], hi[k, 1]])
      top[i0:i1, j0:j1], bottom[i0:i1, j0:j1] = hi[k, 2], lo[k, 2]
      top_geom[i0:i1, j0:j1] = ids[k]
    hf_index = np.full(top.shape, -1, dtype=np.int64)
    for f in range(len(hf_lo)):
      i0, i1 = np.searchsorted(xs, [hf_lo[f, 0], hf_hi[f, 0]])
      j0, j1 = np.searchsorted(ys, [hf_lo[f, 1], hf_hi[f, 1]])
      hf_index[i0:i1, j0:j1] = f
    self.hf_index = torch.from_numpy(hf_index)
    self.xs, self.ys = torch.from_numpy(xs), torch.from_numpy(ys)
    self.top, self.top_geom = torch.from_numpy(top), torch.from_numpy(top_geom)
    self.bottom = torch.from_numpy(bottom)
    # The same tables flat (cell i * ny + j): one `take` per query instead of 2-D indexing.
    self._flat_tables = tuple(t.reshape(-1) for t in (self.top, self.bottom, self.top_geom))
    self._flat_hf_index = self.hf_index.reshape(-1)
    # Base-plane z by geom id + 1 (index 0: no geom), -inf for every geom but a height field.
    base = torch.full((model.ngeom + 1,), -torch.inf, dtype=DTYPE)
    base[self.hfield_geoms.long() + 1] = self.hf_pos[:, 2]
    self._field_base_z = base

  def _build_hfields(self, model, data, ids: list[int]) -> None:
    """Height fields as one stack ``[F, nrow, ncol]`` (elevation times e_z) with their centres
    and half sizes; they must share one grid shape (mjlab's rough tiles do)."""
    self.hfield_geoms = torch.tensor(ids, dtype=torch.int32)
    self.hf_pos = torch.zeros(0, 3, dtype=DTYPE)
    self.hf_half = torch.zeros(0, 2, dtype=DTYPE)
    if not ids:
      return
    hids = [int(model.geom_dataid[g]) for g in ids]
    shapes = {(int(model.hfield_nrow[h]), int(model.hfield_ncol[h])) for h in hids}
    if len(shapes) > 1:
      raise ValueError(f"the terrain's height fields differ in grid shape: {sorted(shapes)}")
    nrow, ncol = shapes.pop()
    grids = [
      model.hfield_data[model.hfield_adr[h] : model.hfield_adr[h] + nrow * ncol].reshape(nrow, ncol)
      * model.hfield_size[h, 2]
      for h in hids
    ]
    self.hf_grid = torch.from_numpy(np.stack(grids).astype(_NP_DTYPE))  # [F, row=y, col=x]
    self.hf_pos = torch.from_numpy(data.geom_xpos[ids].astype(_NP_DTYPE))  # [F, 3]
    self.hf_half = torch.from_numpy(model.hfield_size[hids, :2].astype(_NP_DTYPE))  # [F, 2]

  def heights(
    self, xy_w: torch.Tensor
  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Surface seen from above at world points `xy_w` ``[..., 2]``: (top z ``[...]``, -inf where
    no geom is under the point; the bottom z of the box that surface belongs to, -inf on a
    height field; its geom id ``[...]``, -1 where none; its unit normal ``[..., 3]``)."""
    shape = xy_w.shape[:-1]
    xy = xy_w.reshape(-1, 2).to(DTYPE)
    z = torch.full((len(xy),), -torch.inf, dtype=DTYPE)
    floor = torch.full((len(xy),), -torch.inf, dtype=DTYPE)
    geom = torch.full((len(xy),), -1, dtype=torch.int32)
    normal = torch.zeros(len(xy), 3, dtype=DTYPE)
    normal[:, 2] = 1.0
    i = torch.searchsorted(self.xs, xy[:, 0].contiguous(), right=True) - 1
    j = torch.searchsorted(self.ys, xy[:, 1].contiguous(), right=True) - 1
    # The far edges belong to the last cells (MuJoCo's tests are inclusive).
    i = torch.where(xy[:, 0] == self.xs[-1], len(self.xs) - 2, i)
    j = torch.where(xy[:, 1] == self.ys[-1], len(self.ys) - 2, j)
    nx, ny = self.top.shape
    inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    cell = i * ny + j
    top, bottom, top_geom = self._flat_tables
    if bool(inside.all()):  # the usual case: every ray over the terrain
      point = torch.arange(len(xy))
      z, floor, geom = top.take(cell), bottom.take(cell), top_geom.take(cell)
    else:
      point = torch.nonzero(inside).squeeze(1)
      cell = cell[point]
      z[point], floor[point], geom[point] = top.take(cell), bottom.take(cell), top_geom.take(cell)
    field = self._flat_hf_index.take(cell)
    on = field >= 0
    if bool(on.any()):
      self._hfields(xy, z, floor, geom, normal, point[on], field[on])
    if len(self._solid_ids):
      self._solids(xy, z, floor, geom, normal)
    return z.reshape(shape), floor.reshape(shape), geom.reshape(shape), normal.reshape(*shape, 3)

  def _hfields(self, xy, z, floor, geom, normal, point, field) -> None:
    """Raise `z` at points `point` over height fields `field` to the field's triangle surface
    where it is higher (in place)."""
    nrow, ncol = self.hf_grid.shape[1:]
    half = self.hf_half[field]
    dx, dy = 2 * half[:, 0] / (ncol - 1), 2 * half[:, 1] / (nrow - 1)
    lxy = xy[point] - self.hf_pos[field, :2]
    sx, sy = (lxy[:, 0] + half[:, 0]) / dx, (lxy[:, 1] + half[:, 1]) / dy
    c = sx.floor().clamp(0, ncol - 2).long()
    r = sy.floor().clamp(0, nrow - 2).long()
    u, v = sx - c, sy - r
    grid = self.hf_grid.reshape(-1)  # [F * nrow * ncol]: one `take` per corner
    k00 = (field * nrow + r) * ncol + c
    d00, d10 = grid.take(k00), grid.take(k00 + 1)
    d01, d11 = grid.take(k00 + ncol), grid.take(k00 + ncol + 1)
    lower = u >= v  # triangle (c, r), (c+1, r), (c+1, r+1); else (c, r), (c+1, r+1), (c, r+1)
    h = torch.where(
      lower, d00 + u * (d10 - d00) + v * (d11 - d10), d00 + v * (d01 - d00) + u * (d11 - d01)
    )
    h = h + self.hf_pos[field, 2]
    # The triangle's normal, ~ (-dz/dx, -dz/dy, 1).
    gx = torch.where(lower, (d10 - d00) / dx, (d11 - d01) / dx)
    gy = torch.where(lower, (d11 - d10) / dy, (d01 - d00) / dy)
    n = torch.stack((-gx, -gy, torch.ones_like(gx)), -1)
    n = n / torch.linalg.vector_norm(n, dim=-1, keepdim=True)
    higher = h > z[point]
    sel = point[higher]
    z[sel], floor[sel] = h[higher], -torch.inf
    geom[sel], normal[sel] = self.hfield_geoms[field[higher]], n[higher]

  def _field_base(self, geom: torch.Tensor) -> torch.Tensor:
    """The base plane (geom z) of the height field `geom` ``[...]`` names, -inf for others."""
    return self._field_base_z.take(geom.long() + 1)

  def cast_down(
    self, pnt_w: torch.Tensor, max_distance: float
  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Rays from `pnt_w` ``[..., 3]`` straight down: (distance ``[...]``, -1 for a miss or a hit
    beyond `max_distance`; geom id ``[...]``, -1 for a miss; hit normal ``[..., 3]``, zero for a
    miss). A ray starting inside a box hits its bottom face (normal -z, which mjlab's
    `TerrainHeightSensor` reads as zero clearance); one under a height field's surface hits its
    base plane (normal +z), as MuJoCo Warp's rays do."""
    top, bottom, geom, normal = self.heights(pnt_w[..., :2])
    z0 = pnt_w[..., 2].to(DTYPE)
    inside = z0 < top
    in_box, in_field = inside & torch.isfinite(bottom), inside & ~torch.isfinite(bottom)
    # Under a height field's surface: its base plane, the geom's z.
    dist = torch.where(in_box, z0 - bottom, z0 - top)
    dist = torch.where(in_field, z0 - self._field_base(geom), dist)
    normal = torch.where(in_box.unsqueeze(-1), normal.new_tensor((0.0, 0.0, -1.0)), normal)
    normal = torch.where(in_field.unsqueeze(-1), normal.new_tensor((0.0, 0.0, 1.0)), normal)
    miss = ~torch.isfinite(dist) | (dist < 0) | (dist > max_distance)
    dist = dist.masked_fill(miss, -1.0)
    geom = geom.masked_fill(miss, -1)
    normal = normal.masked_fill(miss.unsqueeze(-1), 0.0)
    return dist, geom, normal
