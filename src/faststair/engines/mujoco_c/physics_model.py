"""The MuJoCo C engine's physics model: the scene mjlab compiled, without its visual meshes.

A visual-only geom (``contype = conaffinity = 0``, in no explicit contact pair) never touches
the physics: MuJoCo only places it (``geom_xpos``, ``geom_xmat``) for rendering. Its mesh still
costs every env: the G1's 35 visual meshes (196 k vertices) hold 0.79 M BVH nodes, and each
`MjData` carries one ``bvh_active`` byte per node (0.75 MB per env) that every ``mj_step``
clears. The physics model keeps every geom, in mjlab's order, and turns each visual-only mesh
geom into a tiny sphere placed where mjlab's model places the mesh, so the engine's arrays
(``[num_envs, ngeom, ...]`` mirrors, per-env model rows) keep their shapes and every field a
term reads keeps its value. `physics_model` then checks that every other model array equals
mjlab's, so a change of physics cannot slip in.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
  from mjlab.sim.sim import MujocoCfg

VISUAL_GEOM_FIELDS = frozenset({"geom_type", "geom_size", "geom_dataid"})
"""Geom fields that differ on the visual-only geoms (sphere for mesh, its radius, no mesh).
A kept mesh geom's ``geom_dataid`` is renumbered with the meshes: compared by mesh name."""
COPIED_GEOM_FIELDS = ("geom_pos", "geom_quat", "geom_aabb", "geom_rbound")
"""Geom fields MuJoCo derives from a geom's mesh: copied from mjlab's model for those geoms."""
COPIED_FIELDS = ("dof_length",)
"""Model fields the compiler derives from every geom's extent (mesh ones included): copied."""
MESH_PREFIXES = ("mesh_", "bvh_", "name_", "names_map")
"""Arrays sized by the meshes or the names, which the physics model drops or renumbers (the
bodies' BVH nodes and the kept meshes are compared on their own)."""
SPHERE_RADIUS = 1e-3
"""Radius of the sphere that stands in for a visual mesh [m]."""


def visual_mesh_geoms(model: mujoco.MjModel) -> np.ndarray:
  """Ids of the mesh geoms nothing physical sees: no contype or conaffinity bit, in no explicit
  ``<pair>`` and named by no sensor. None at all when the model has a rangefinder, whose ray
  hits every geom, visual ones included."""
  if (model.sensor_type == mujoco.mjtSensor.mjSENS_RANGEFINDER).any():
    return np.zeros(0, dtype=int)
  seen = set(model.pair_geom1.tolist()) | set(model.pair_geom2.tolist())
  geom = mujoco.mjtObj.mjOBJ_GEOM
  seen |= set(model.sensor_objid[model.sensor_objtype == geom].tolist())
  seen |= set(model.sensor_refid[model.sensor_reftype == geom].tolist())
  free = (model.geom_contype == 0) & (model.geom_conaffinity == 0)
  mesh = model.geom_type == mujoco.mjtGeom.mjGEOM_MESH
  return np.array([g for g in np.flatnonzero(free & mesh) if g not in seen], dtype=int)


def physics_model(
  spec: mujoco.MjSpec, model: mujoco.MjModel, options: MujocoCfg | None = None
) -> mujoco.MjModel:
  """`model` (mjlab's compilation of `spec`, with mjlab's solver `options` applied) without
  its visual-only meshes.

  Raises `RuntimeError` naming the field if any model array other than the visual geoms'
  mesh data differs from `model`'s.
  """
  visual = visual_mesh_geoms(model)
  if visual.size == 0:
    return model
  stripped = spec.copy()
  geoms = stripped.geoms
  if len(geoms) != model.ngeom:
    raise RuntimeError(f"the spec holds {len(geoms)} geoms, its model {model.ngeom}")
  strip = set(visual.tolist())
  kept_meshes = set()
  for g, geom in enumerate(geoms):
    if g in strip:
      geom.meshname = ""
      geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
      geom.size = [SPHERE_RADIUS, 0.0, 0.0]
    elif geom.meshname:  # a mesh geom, or a primitive or SDF fitted to / built on a mesh
      kept_meshes.add(geom.meshname)
  for mesh in list(stripped.meshes):
    if mesh.name not in kept_meshes:
      stripped.delete(mesh)
  out = stripped.compile()
  if options is not None:
    options.apply(out)
  for field in COPIED_GEOM_FIELDS:
    getattr(out, field)[visual] = getattr(model, field)[visual]
  for field in COPIED_FIELDS:
    getattr(out, field)[:] = getattr(model, field)
  check_same_physics(model, out, visual)
  return out


def check_same_physics(model: mujoco.MjModel, other: mujoco.MjModel, visual: np.ndarray) -> None:
  """Every array of `other` equals `model`'s, except the mesh, BVH and name arrays and the
  `VISUAL_GEOM_FIELDS` of the geoms `visual`; so do the options (``opt``), the solver's mean
  inertia, the kept meshes (by name) and the bodies' BVHs. Else a `RuntimeError` naming the
  first field that differs."""
  if other.ngeom != model.ngeom or other.geom_bodyid.tolist() != model.geom_bodyid.tolist():
    raise RuntimeError("the physics model's geoms are not mjlab's, in mjlab's order")
  others = np.setdiff1d(np.arange(model.ngeom), visual)
  pairs = [(f, getattr(model, f), getattr(other, f)) for f in dir(model) if not f.startswith("_")]
  pairs = [(f, a, b) for f, a, b in pairs if isinstance(a, np.ndarray)]
  pairs += [(f"opt.{f}", getattr(model.opt, f), getattr(other.opt, f)) for f in _fields(model.opt)]
  pairs.append(("stat.meaninertia", model.stat.meaninertia, other.stat.meaninertia))
  pairs += _body_bvh(model, other) + _kept_meshes(model, other)
  for field, a, b in pairs:
    if field.startswith(MESH_PREFIXES):
      continue
    a, b = np.asarray(a), np.asarray(b)
    if field in VISUAL_GEOM_FIELDS:
      a, b = a[others], b[others]
    if field == "geom_dataid":
      a, b = _data_names(model, others), _data_names(other, others)
    if a.shape != b.shape or not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
      raise RuntimeError(
        f"model.{field} differs between mjlab's model and the MuJoCo C engine's physics model"
      )


def _fields(struct) -> list[str]:
  """The numeric attributes of an MjOption-like struct."""
  return [
    f
    for f in dir(struct)
    if not f.startswith("_") and isinstance(getattr(struct, f), (int, float, np.ndarray))
  ]


def _body_bvh(model: mujoco.MjModel, other: mujoco.MjModel) -> list[tuple[str, object, object]]:
  """The bodies' BVH nodes (the midphase's tree), which come before the meshes' in both."""
  n = int((model.body_bvhadr + model.body_bvhnum).max(initial=0))
  fields = ("bvh_aabb", "bvh_child", "bvh_nodeid", "bvh_depth")
  return [(f"body {f}", getattr(model, f)[:n], getattr(other, f)[:n]) for f in fields]


def _kept_meshes(model: mujoco.MjModel, other: mujoco.MjModel) -> list[tuple[str, object, object]]:
  """Vertices and faces of the meshes the physics model keeps, matched by name."""
  out = []
  for name in sorted({other.mesh(i).name for i in range(other.nmesh)}):
    a, b = model.mesh(name), other.mesh(name)
    for field, adr, num in (("vert", "vertadr", "vertnum"), ("face", "faceadr", "facenum")):
      rows = [
        getattr(m, f"mesh_{field}")[int(getattr(x, adr)[0]) :][: int(getattr(x, num)[0])]
        for m, x in ((model, a), (other, b))
      ]
      out.append((f"mesh {name!r} {field}", *rows))
  return out


def _data_names(model: mujoco.MjModel, geoms: np.ndarray) -> np.ndarray:
  """Per geom of `geoms`: its mesh's name for a mesh geom, else its data id (hfield, none)."""
  mesh = mujoco.mjtGeom.mjGEOM_MESH
  return np.array(
    [
      model.mesh(model.geom_dataid[g]).name if model.geom_type[g] == mesh else model.geom_dataid[g]
      for g in geoms
    ],
    dtype=object,
  )
