"""The MuJoCo C engine's physics model: mjlab's scene without visual meshes, the same physics."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mjlab.scene import Scene

from faststair.engines import make_env
from faststair.engines.mujoco_c.physics_model import (
  check_same_physics,
  physics_model,
  visual_mesh_geoms,
)
from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.stairs_env_cfg import stairs_env_cfg


@pytest.fixture(scope="module")
def g1_scene():
  """mjlab's G1 stair scene, its model as mjlab compiles it, and its solver options."""
  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN)
  cfg.scene.num_envs = 1
  gen = cfg.scene.terrain.terrain_generator
  gen.num_rows, gen.num_cols = 2, 4
  scene = Scene(cfg.scene, device="cpu")
  model = scene.spec.compile()
  cfg.sim.mujoco.apply(model)
  return scene.spec, model, cfg.sim.mujoco


def test_visual_meshes_go_and_the_geoms_stay(g1_scene):
  spec, model, options = g1_scene
  visual = visual_mesh_geoms(model)
  assert visual.size == 35  # the G1's visual meshes; its collision geoms are primitives
  out = physics_model(spec, model, options)
  assert out.nmesh == 0 and out.ngeom == model.ngeom
  assert out.nbvh < model.nbvh / 100  # 0.79 M mesh BVH nodes, each a byte of every MjData
  assert (out.geom_type[visual] == mujoco.mjtGeom.mjGEOM_SPHERE).all()
  assert out.opt.timestep == model.opt.timestep and out.opt.iterations == model.opt.iterations


def test_same_trajectory_and_geom_poses(g1_scene):
  """From the same state and controls, 100 physics steps agree to the last bit, and the
  visual geoms sit where mjlab's model puts them."""
  spec, model, options = g1_scene
  out = physics_model(spec, model, options)
  rng = np.random.default_rng(0)
  datas = [mujoco.MjData(m) for m in (model, out)]
  for d in datas:
    d.qpos[:] = model.qpos0
    d.qpos[2] = 0.8
  for _ in range(100):
    ctrl = rng.normal(0.0, 0.3, model.nu)
    for m, d in zip((model, out), datas, strict=True):
      d.ctrl[:] = ctrl
      mujoco.mj_step(m, d)
  a, b = datas
  assert a.ncon > 0  # the robot is on the ground
  np.testing.assert_array_equal(a.qpos, b.qpos)
  np.testing.assert_array_equal(a.qvel, b.qvel)
  np.testing.assert_array_equal(a.geom_xpos, b.geom_xpos)
  np.testing.assert_array_equal(a.geom_xmat, b.geom_xmat)


def test_a_changed_physics_field_is_named(g1_scene):
  spec, model, options = g1_scene
  out = physics_model(spec, model, options)
  visual = visual_mesh_geoms(model)
  check_same_physics(model, out, visual)
  mass = out.body_mass[3]
  out.body_mass[3] += 0.1
  with pytest.raises(RuntimeError, match="model.body_mass differs"):
    check_same_physics(model, out, visual)
  out.body_mass[3] = mass
  out.geom_size[0, 0] += 0.01  # a collision geom, not a visual one
  with pytest.raises(RuntimeError, match="model.geom_size differs"):
    check_same_physics(model, out, visual)
  out.geom_size[0, 0] = model.geom_size[0, 0]
  out.opt.timestep *= 2
  with pytest.raises(RuntimeError, match="model.opt.timestep differs"):
    check_same_physics(model, out, visual)


def test_meshes_a_sensor_sees_are_kept(g1_scene):
  """A rangefinder's ray hits visual geoms too: then nothing is stripped."""
  spec, model, options = g1_scene
  with_ray = spec.copy()
  with_ray.add_sensor(
    name="ray", type=mujoco.mjtSensor.mjSENS_RANGEFINDER, objtype=mujoco.mjtObj.mjOBJ_SITE,
    objname=with_ray.sites[0].name, intprm=[1, 0, 0],
  )  # fmt: skip
  ray_model = with_ray.compile()
  assert visual_mesh_geoms(ray_model).size == 0
  assert physics_model(with_ray, ray_model) is ray_model


def test_a_model_without_visual_meshes_is_kept():
  spec = mujoco.MjSpec.from_string(
    '<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>'
  )
  model = spec.compile()
  assert physics_model(spec, model) is model


def test_the_engine_steps_it_and_keeps_small_mirrors():
  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN)
  cfg.scene.num_envs = 2
  gen = cfg.scene.terrain.terrain_generator
  gen.num_rows, gen.num_cols = 2, 4
  env = make_env(cfg, "cpu", engine="mujoco", threads=1)
  try:
    sim = env.sim
    assert sim.physics_model.nmesh == 0 and sim.mj_model.nmesh == 35  # renders as before
    # MuJoCo Warp's contact and constraint rows, which no term reads on this engine: the rest
    # pose's, not the task's 1,500 per env.
    assert sim.wp_data.njmax < cfg.sim.njmax
  finally:
    env.close()
