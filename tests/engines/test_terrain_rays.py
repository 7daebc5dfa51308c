"""`StaticTerrainCaster` against hand-computed heights and against MuJoCo's own `mj_ray`."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from faststair.engines.mujoco_c.terrain_rays import StaticTerrainCaster

# Two stacked boxes (a step of 0.2 m onto a 0.1 m slab), a 3 x 3 height field, an invisible box,
# a box in another group, and around (0, 6) a box turned 45 deg about z and an upright cylinder
# (the sim-to-sim tower's kinds). The height field spans x, y in [-1, 1] around (5, 0),
# elevation 0.3 m: data rows are y, columns x.
XML = """
<mujoco>
  <asset>
    <hfield name="hf" nrow="3" ncol="3" size="1 1 0.3 0.1"
            elevation="0 0 0  0 1 0  0 0 0.5"/>
  </asset>
  <worldbody>
    <geom name="slab" type="box" pos="0 0 0.05" size="1 1 0.05"/>
    <geom name="step" type="box" pos="0.5 0 0.15" size="0.5 1 0.05"/>
    <geom name="field" type="hfield" hfield="hf" pos="5 0 0"/>
    <geom name="ghost" type="box" pos="0 3 1" size="0.5 0.5 1" rgba="1 1 1 0"/>
    <geom name="other" type="box" pos="0 -3 1" size="0.5 0.5 1" group="3"/>
    <geom name="turned" type="box" pos="0 6 0.25" size="0.5 0.1 0.25" euler="0 0 45"/>
    <geom name="column" type="cylinder" pos="0.6 6 0.4" size="0.3 0.4"/>
    <body name="ball" pos="0 0 2"><freejoint/><geom type="sphere" size="0.1" group="2"/></body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def scene():
  model = mujoco.MjModel.from_xml_string(XML)
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  return model, data, StaticTerrainCaster(model, data, (0,))


def _heights(caster, points):
  z, _, geom, _ = caster.heights(torch.tensor(points, dtype=torch.float64))
  return z.numpy(), geom.numpy()


def test_box_tops_by_hand(scene):
  model, _, caster = scene
  z, geom = _heights(caster, [[-0.5, 0.0], [0.5, 0.5], [0.99, -0.99], [2.5, 0.0], [0.0, 3.0]])
  np.testing.assert_allclose(z[:2], [0.1, 0.2])  # the slab, then the step on it
  assert z[2] == pytest.approx(0.2)
  assert np.isneginf(z[3]) and geom[3] == -1  # nothing there
  assert np.isneginf(z[4])  # the invisible box is not hit
  assert [model.geom(int(g)).name for g in geom[:2]] == ["slab", "step"]


def test_turned_box_and_cylinder_by_hand(scene):
  model, _, caster = scene
  r = 0.3 / np.sqrt(2)
  points = [
    [0.3, 6.3],  # box frame (x, y) = (0.3 sqrt 2, 0): on the turned box, 0.5
    [0.3, 5.7],  # box frame (0, -0.3 sqrt 2), past its 0.1 half width: nothing
    [-0.3, -0.3 + 6],  # box frame (-0.3 sqrt 2, 0): on it
    [0.6 + 0.29, 6.0],  # 0.29 from the cylinder's axis: its top, 0.8
    [0.6 + r + 0.01, 6.0 + r + 0.01],  # 0.314 from the axis: outside
  ]
  z, geom = _heights(caster, points)
  assert z[0] == pytest.approx(0.5) and np.isneginf(z[1]) and z[2] == pytest.approx(0.5)
  assert z[3] == pytest.approx(0.8) and np.isneginf(z[4])
  assert [model.geom(int(g)).name for g in geom[[0, 2, 3]]] == ["turned", "turned", "column"]


def test_solids_over_boxes_inside_them_and_alone():
  """A cylinder standing on the slab wins where it is higher; a ray starting inside a turned
  box or a cylinder hits its bottom face (as inside an axis-aligned box); a terrain of solids
  only builds."""
  cap = XML.replace(
    '<geom name="ghost"',
    '<geom name="cap" type="cylinder" pos="-0.5 -0.5 0.2" size="0.1 0.1"/>\n    <geom name="ghost"',
  )
  model = mujoco.MjModel.from_xml_string(cap)
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  caster = StaticTerrainCaster(model, data, (0,))
  z, geom = _heights(caster, [[-0.5, -0.5], [-0.5, -0.3]])
  assert z[0] == pytest.approx(0.3) and model.geom(int(geom[0])).name == "cap"
  assert z[1] == pytest.approx(0.1) and model.geom(int(geom[1])).name == "slab"
  inside = torch.tensor([[0.3, 6.3, 0.2], [0.6, 6.0, 0.5]], dtype=torch.float64)
  dist, geom, normal = caster.cast_down(inside, max_distance=3.0)
  np.testing.assert_allclose(dist.numpy(), [0.2, 0.5])  # the bottoms at z = 0
  assert [model.geom(int(g)).name for g in geom] == ["turned", "column"]
  assert (normal[:, 2] == -1.0).all()
  alone = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><geom type="cylinder" pos="1 2 0.5" size="0.5 0.5"/></worldbody></mujoco>'
  )
  alone_data = mujoco.MjData(alone)
  mujoco.mj_forward(alone, alone_data)
  z, _ = _heights(StaticTerrainCaster(alone, alone_data, (0,)), [[1.2, 2.2], [0.0, 0.0], [1.6, 2]])
  assert z[0] == pytest.approx(1.0) and np.isneginf(z[1:]).all()


def test_solids_in_blocks_give_the_same_heights(scene, monkeypatch):
  """The `[points, solids]` tests run in blocks of `SOLID_BLOCK` pairs: blocks of a few points
  give what one block gives."""
  from faststair.engines.mujoco_c import terrain_rays

  _, _, caster = scene
  pnt = torch.tensor(np.random.default_rng(1).uniform(-0.8, 0.8, (257, 2)) + [0.3, 6.0])
  whole = caster.heights(pnt)
  monkeypatch.setattr(terrain_rays, "SOLID_BLOCK", 5)  # 2 solids: 2 points a block
  blocks = caster.heights(pnt)
  for a, b in zip(whole, blocks, strict=True):
    torch.testing.assert_close(a, b, rtol=0, atol=0)
  assert torch.isfinite(whole[0]).sum() > 50  # the solids were hit


def test_height_field_triangles_by_hand(scene):
  _, _, caster = scene
  # MuJoCo stores the XML's elevation rows from +y down: compiled rows r (y = -1, 0, 1) are
  # D = [[0, 0, 0.5], [0, 1, 0], [0, 0, 0]], columns c at x = 4, 5, 6. In cell (r, c) at
  # fractions (u, v): u >= v: z = 0.3 (d00 + u (d10 - d00) + v (d11 - d10)), else
  # z = 0.3 (d00 + v (d01 - d00) + u (d11 - d01)), with d10 = D[r][c+1], d01 = D[r+1][c].
  points = [
    [4.75, -0.75],  # cell (0, 0), u .75 v .25: 0.3 (0 + 0 + .25 (1 - 0)) = 0.075
    [4.25, -0.25],  # cell (0, 0), u .25 v .75: 0.3 (0 + 0 + .25 (1 - 0)) = 0.075
    [5.0, 0.0],  # the centre sample: 0.3
    [6.0, -1.0],  # the far corner sample (an edge: inclusive): 0.3 * 0.5
    [5.75, -0.5],  # cell (0, 1), u .75 v .5: 0.3 (0 + .75 (.5 - 0) + .5 (0 - .5)) = 0.0375
  ]
  z, _ = _heights(caster, points)
  # float32 casts (as MuJoCo Warp's): within a few float32 ulps of the exact values.
  np.testing.assert_allclose(z, [0.075, 0.075, 0.3, 0.15, 0.0375], atol=1e-7)


def test_agrees_with_mj_ray_from_above(scene):
  model, data, caster = scene
  gen = np.random.default_rng(0)
  xy = np.concatenate(
    [
      gen.uniform(-1.2, 1.2, (300, 2)),
      gen.uniform(-1.1, 1.1, (300, 2)) + [5, 0],
      gen.uniform(-0.8, 0.8, (300, 2)) + [0.3, 6],  # the turned box and the cylinder
    ]
  )
  pnt = np.c_[xy, np.full(len(xy), 1.5)]
  dist, geom, _ = caster.cast_down(torch.from_numpy(pnt), max_distance=3.0)
  group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
  gid = np.zeros(1, dtype=np.int32)
  ref = np.array(
    [mujoco.mj_ray(model, data, p, np.array([0.0, 0, -1]), group, 1, -1, gid) for p in pnt]
  )
  np.testing.assert_allclose(dist.numpy(), ref, atol=1e-6)


def test_rays_from_inside_the_terrain_and_out_of_range(scene):
  _, _, caster = scene
  pnt = torch.tensor([[0.5, 0.0, 0.15], [5.0, 0.0, 0.1], [-0.5, 0.0, 4.0]], dtype=torch.float64)
  dist, geom, normal = caster.cast_down(pnt, max_distance=3.0)
  # Inside the step box: its bottom face, 0.05 below, facing down (zero clearance in mjlab).
  assert dist[0] == pytest.approx(0.05) and normal[0, 2] == -1.0
  # Under the height field's surface (0.3 there): its base plane at z = 0, facing up.
  assert dist[1] == pytest.approx(0.1) and normal[1, 2] == 1.0
  # 3.9 m above the slab with max_distance 3: a miss.
  assert dist[2] == -1 and geom[2] == -1 and (normal[2] == 0).all()


def test_geoms_it_cannot_cast_onto_are_named():
  for change, kind in (('type="box" euler="10 0 0"', "box"), ('type="sphere"', "sphere")):
    model = mujoco.MjModel.from_xml_string(
      XML.replace('name="step" type="box"', f'name="step" {change}')
    )
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with pytest.raises(ValueError, match=f"geom 'step' is a {kind} with rotation"):
      StaticTerrainCaster(model, data, (0,))
  with pytest.raises(ValueError, match="static terrain only; geom .* is on a moving body"):
    StaticTerrainCaster(mujoco.MjModel.from_xml_string(XML), mujoco.MjData(model), (2,))
