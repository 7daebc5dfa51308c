"""Collision models of the G1's soles: mjlab's seven capsules per foot, or leaner stand-ins.

mjlab's G1 (``g1.xml``) models each sole as 7 capsules of radius 1 cm at z = -0.025 m in the
ankle-roll link, spanning x in [-0.064, 0.142] m and y in [-0.036, 0.036] m with their caps:
a flat foot on flat ground touches with 14 capsule ends, and contacts are most of MuJoCo's
step on this task (docs/engines.md). The stand-ins keep that sole's footprint, its bottom
(z = -0.035 m, 2 mm above the ``*_foot`` site the planner reads) and mjlab's names for the
collision geoms, so mjlab's collision rules (condim 3, priority 1, friction 0.6 on
``(left|right)_foot[1-7]_collision``), the feet contact sensor (the ankle-roll subtree) and
every term that names the feet apply to them unchanged:

- ``capsules2``: two of mjlab's capsules per sole, its long outer ones (2 and 6);
- ``box``: one box per sole, as MuJoCo Playground's G1;
- ``spheres``: four spheres of radius 1 cm at the capsules' outer end centres (the sole's
  corners), one contact each at most.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:  # mujoco is imported where a spec is edited: the CLI's help must not wait
  import mujoco

FootModel = Literal["capsules", "capsules2", "box", "spheres"]
"""A sole collision model of the G1 (``capsules``: mjlab's own)."""
FOOT_MODELS: tuple[str, ...] = ("capsules", "capsules2", "box", "spheres")
KEPT_CAPSULES = (2, 6)
"""``capsules2``: mjlab's two long outer capsules of each sole (y = -+0.018 m), kept."""

SIDES = ("left", "right")
SOLE_Z = -0.025
"""Height of the capsules' axes in the ankle-roll link [m]."""
RADIUS = 0.01
"""mjlab's foot capsule radius, kept for the spheres and as the box's half height [m]."""
SOLE_X = (-0.054, 0.132)
SOLE_Y = (-0.026, 0.026)
"""The capsules' outer end centres in the ankle-roll link [m] (the footprint less the caps)."""


def foot_geom_names(model: FootModel) -> tuple[str, ...]:
  """The collision geoms of both soles under `model`, left first, in mjlab's naming."""
  if model == "capsules2":
    return tuple(f"{s}_foot{i}_collision" for s in SIDES for i in KEPT_CAPSULES)
  count = {"capsules": 7, "box": 1, "spheres": 4}[model]
  return tuple(f"{s}_foot{i}_collision" for s in SIDES for i in range(1, count + 1))


def with_feet(
  spec_fn: Callable[[], mujoco.MjSpec], model: FootModel
) -> Callable[[], mujoco.MjSpec]:
  """`spec_fn` (mjlab's G1 spec) with its sole capsules replaced by `model`'s geoms."""
  if model not in FOOT_MODELS:
    raise ValueError(f"foot model must be one of {', '.join(FOOT_MODELS)}; got {model!r}")
  if model == "capsules":
    return spec_fn

  def edited() -> mujoco.MjSpec:
    spec = spec_fn()
    for side in SIDES:
      old = [spec.geom(f"{side}_foot{i}_collision") for i in range(1, 8)]
      if any(g is None for g in old):
        raise ValueError(f"the G1 spec has no seven {side}_foot[1-7]_collision capsules")
      if model == "capsules2":
        for i, g in enumerate(old, start=1):
          if i not in KEPT_CAPSULES:
            spec.delete(g)
        continue
      body, template = old[0].parent, old[0]
      for g in old:
        spec.delete(g)
      for i, (geom_type, size, pos) in enumerate(_sole(model), start=1):
        geom = body.add_geom(name=f"{side}_foot{i}_collision", type=geom_type, size=size, pos=pos)
        geom.rgba, geom.group = template.rgba, template.group
    return spec

  return edited


def _sole(model: FootModel) -> list[tuple[int, list[float], list[float]]]:
  """(type, size, pos) of each geom of one sole under `model` (ankle-roll link frame)."""
  import mujoco

  if model == "box":
    half = [(SOLE_X[1] - SOLE_X[0]) / 2 + RADIUS, (SOLE_Y[1] - SOLE_Y[0]) / 2 + RADIUS, RADIUS]
    centre = [(SOLE_X[0] + SOLE_X[1]) / 2, (SOLE_Y[0] + SOLE_Y[1]) / 2, SOLE_Z]
    return [(mujoco.mjtGeom.mjGEOM_BOX, half, centre)]
  return [
    (mujoco.mjtGeom.mjGEOM_SPHERE, [RADIUS, 0.0, 0.0], [x, y, SOLE_Z])
    for x in SOLE_X
    for y in SOLE_Y
  ]
