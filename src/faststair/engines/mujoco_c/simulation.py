"""mjlab's `Simulation` with its physics on MuJoCo C: N simulations stepped by mjbatch.

mjlab's managers, entities, sensors and every FastStair term reach physics only through
``sim.data`` and ``sim.model``: bridges that expose MuJoCo Warp's arrays as float32 torch views
(``[num_envs, ...]``), written only by ``field[idx] = value``. This simulation keeps those arrays
exactly as mjlab builds them on the CPU (they are the views every consumer already holds) and
moves the physics under them, onto mjbatch's `Batch` (PyPI ``mjbatch-uni``: MuJoCo C's
``mj_step`` over N integration states on a C++ thread pool, with the GIL released). This is the
one module that imports mjbatch; MuJoCo 4's own batched executor replaces it here alone.

- The batch steps `physics_model`: mjlab's model without its visual meshes, the same physics
  field by field; the mirrors keep MuJoCo Warp's arrays but only the rest pose's contact and
  constraint rows, which nothing reads on this engine.
- The batch's float32 bindings (``Batch.bind(field, float32)``) are its copies of the mirrored
  fields: copied out of C after every physics call, and copied into C before the next one
  element by element, only where they changed. ``step()`` / ``forward()`` copy the mirrors of
  the input fields into them (so any in-place write of a term counts, and C keeps float64
  wherever no term wrote), run one ``Batch.step()`` / ``Batch.forward()``, then copy
  ``sensordata`` back at once (mjlab's sensors keep views of it, taken at start-up, and the
  contact sensors read them every substep) and every other mirrored field when it is next read
  (``sim.data.<field>``), so a field no term reads is never copied into torch.
- One ``Batch.step()`` per mjlab substep: mjlab's decimation loop applies the actions, writes
  the scene and updates the contact sensors (their air and contact times) after every substep,
  and that loop is the task's step order (``Batch.step(nstep=decimation)`` would sample the feet
  once per control step instead; `faststair bench env` times it as the physics limit).
- Per-env model fields (domain randomisation): mjlab expands them to ``[num_envs, ...]`` and its
  events write rows; they are copied into the batch's per-simulation rows (``Batch.expand``),
  which mjbatch applies before each simulation runs. ``recompute_constants`` runs mjlab's own
  ``set_const`` on those rows, so the constants are MuJoCo Warp's, bit for bit, on both engines.
- ``reset(env_ids)``: mjlab's `reset_data` on the arrays (it leaves derived quantities such as
  ``cvel`` as they were, which FastStair's terms rely on) and ``Batch.reset`` on the C side.
- ``sense()``: the map scan's vertical rays against the static terrain
  (`StaticTerrainCaster`), written into the sensor's buffers between mjlab's ``prepare()`` and
  ``finalize()``.

State in C stays float64: an element is written back to C only when a term changed it (a
reset env's state is mjlab's float32 reset values, as on the thread-pool engine before).
"""

from __future__ import annotations

import copy
import time
from collections import defaultdict

import mjbatch
import mujoco
import mujoco_warp as mjwarp
import numpy as np
import torch
import warp as wp
from mjlab.sensor.raycast_sensor import RayCastSensor
from mjlab.sim.sim import Simulation
from mjlab.sim.sim_data import WarpBridge

from faststair.engines.mujoco_c.physics_model import physics_model
from faststair.engines.mujoco_c.terrain_rays import StaticTerrainCaster
from faststair.utils.errors import FastStairInputError

INPUT_FIELDS = (
  "qpos",
  "qvel",
  "act",
  "ctrl",
  "qfrc_applied",
  "xfrc_applied",
  "mocap_pos",
  "mocap_quat",
)
"""Data fields the managers write and MuJoCo reads: copied into C where they changed."""
STATE_FIELDS = ("qpos", "qvel", "act", "qacc_warmstart")
"""Input fields that physics also advances (so they are stale after a step until read)."""
DERIVED_FIELDS = (
  "qacc",
  "qacc_warmstart",
  "xpos",
  "xquat",
  "xmat",
  "xipos",
  "ximat",
  "cvel",
  "cacc",
  "cfrc_int",
  "cfrc_ext",
  "subtree_com",
  "subtree_linvel",
  "subtree_angmom",
  "site_xpos",
  "site_xmat",
  "geom_xpos",
  "geom_xmat",
  "ten_length",
  "ten_velocity",
  "actuator_length",
  "actuator_velocity",
  "actuator_force",
  "qfrc_actuator",
  "qfrc_smooth",
  "qfrc_passive",
  "qfrc_bias",
  "qfrc_constraint",
  "sensordata",
)
"""Fields MuJoCo computes, copied out of C when read after a step or forward."""
MIRRORED = frozenset(INPUT_FIELDS + DERIVED_FIELDS + ("time",))
UNPATCHED_CONST_FIELDS = ("eq_data", "qpos_spring")
"""Model fields MuJoCo Warp's `set_const` may change that mjlab does not expand per env."""


RENDER_ONLY_PREFIXES = ("cam_", "light_")
"""Model fields no physics step reads (camera and light poses: mjlab's `set_const` recomputes
their references, which mjlab does not expand per env): `check_model_writes` skips them."""


class MirrorUnavailable(AttributeError):
  """A term read a physics field the MuJoCo C engine does not mirror."""


class _DataBridge(WarpBridge):
  """mjlab's data bridge, refreshing a field from C on its first read after a step."""

  def __init__(self, struct, sim: MujocoCSimulation) -> None:
    super().__init__(struct)
    object.__setattr__(self, "_sim", sim)

  def __getattr__(self, name: str):
    sim = object.__getattribute__(self, "_sim")
    if name in sim._stale:
      sim._pull(name)
    elif name in sim._not_mirrored:
      raise MirrorUnavailable(
        f"sim.data.{name} is not computed by the MuJoCo C engine (mirrored fields: "
        f"{', '.join(sorted(MIRRORED))}); run this task on --engine mjlab"
      )
    return super().__getattr__(name)


class MujocoCSimulation(Simulation):
  """The stepping, forward, reset and sensing of a built mjlab `Simulation`, on MuJoCo C.

  `base` is the simulation mjlab built for the env (its MuJoCo Warp arrays on the CPU are the
  bridges' storage); its state is adopted, not rebuilt. mjbatch steps the envs on `threads`
  worker threads.
  """

  def __init__(self, base: Simulation, threads: int, *, spec: mujoco.MjSpec | None = None) -> None:
    from faststair.engines import check_threads

    if not str(base.device).startswith("cpu"):
      raise ValueError(f"the MuJoCo C engine runs on the CPU; got device {base.device!r}")
    check_threads(threads)
    self.__dict__.update(vars(base))
    self.threads = threads
    n = self.num_envs
    # No term reads MuJoCo Warp's contact and constraint arrays here (`_not_mirrored`), so the
    # mirrors are rebuilt with the fewest contact and constraint rows MuJoCo Warp accepts (the
    # rest pose's) instead of the task's nconmax / njmax: 0.33 MiB less per env for the G1.
    self._wp_data = mjwarp.put_data(
      self._mj_model,
      self._mj_data,
      nworld=n,
      nconmax=max(self._mj_data.ncon, 1),
      njmax=max(self._mj_data.nefc, 1),
    )
    # The envs step `physics_model`: mjlab's model without its visual meshes (the same
    # physics, checked field by field; a faster mj_step). Without the `spec` mjlab compiled, or
    # with mesh variants (whose per-env geom_dataid rows number mjlab's meshes), the envs step
    # mjlab's model itself.
    strip = spec is not None and not self.world_to_variant
    self._physics_model = (
      physics_model(spec, self._mj_model, self.cfg.mujoco) if strip else self._mj_model
    )
    stepped = copy.copy(self._physics_model)  # the batch copies it again at construction
    # MuJoCo C would put a diverging env back at qpos0 mid-episode and only warn; MuJoCo Warp
    # lets the NaN through, where mjlab's terminations and nan guard see it.
    stepped.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    self._batch = mjbatch.Batch(stepped, n, num_threads=min(threads, n))
    # Every array and every struct of arrays (``contact``, ``efc``) outside the mirrors.
    self._not_mirrored = {
      name
      for name in dir(self._wp_data)
      if not name.startswith("_") and name not in MIRRORED
      and _holds_arrays(getattr(self._wp_data, name, None))
    }  # fmt: skip
    self._data_bridge = _DataBridge(self._wp_data, self)
    self._np = {f: self._wp_data.__getattribute__(f).numpy().reshape(n, -1) for f in MIRRORED}
    self._bound = {f: _rows(self._batch.bind(f, np.float32), n, f) for f in MIRRORED}
    for f, bound in self._bound.items():
      if self._np[f].shape != bound.shape:
        raise RuntimeError(
          f"sim.data.{f}: MuJoCo Warp holds {self._np[f].shape[1]} per env, C {bound.shape[1]}"
        )
    self._inputs = [f for f in INPUT_FIELDS if self._np[f].shape[1] > 0]
    self._stale: set[str] = set()
    self._casters: list[tuple[object, StaticTerrainCaster]] = []
    self._model_rows: list[tuple[np.ndarray, np.ndarray]] = []
    """Per-env model fields: (the batch's rows, the mirror), both ``[num_envs, size]``."""
    self.phase_s: defaultdict[str, float] = defaultdict(float)
    """Seconds spent so far in "physics" (the batch), "sync" (torch <-> C) and "rays"."""
    self._model_template = {
      name: value.numpy().copy()
      for name in dir(self._wp_model)
      if not name.startswith("_") and isinstance(value := getattr(self._wp_model, name), wp.array)
    }
    """Every model array as mjlab built it, before any event ran (`check_model_writes`)."""
    self._push()

  @property
  def physics_model(self) -> mujoco.MjModel:
    """The model the envs step (mjlab's ``mj_model`` without its visual meshes)."""
    return self._physics_model

  def check_model_writes(self) -> None:
    """A `FastStairInputError` naming the first model field that a term changed without it
    being per env: only the fields mjlab expanded (an event's declared domain-randomisation
    fields and what their recompute derives) reach the batch's simulations, so a write to any
    other one would train a model the engine does not step. `MujocoCRlEnv` calls it once the
    managers are built and the startup events have run."""
    for name, template in self._model_template.items():
      if name in self._expanded_fields or name.startswith(RENDER_ONLY_PREFIXES):
        continue
      now = getattr(self._wp_model, name).numpy()
      if now.shape != template.shape or not np.array_equal(now, template, equal_nan=True):
        raise FastStairInputError(
          f"model.{name} was changed by a task term but is not a per-env field (declare it in "
          "the event's domain-randomisation fields, mjlab's `requires_model_fields`): the "
          "MuJoCo C engine would not step it"
        )

  def integration_states(self) -> np.ndarray:
    """A copy of every env's state in C, float64 ``[num_envs, nstate]``, in `mj_getState`'s
    ``mjSTATE_INTEGRATION`` order (time, qpos, qvel, act, ..., ctrl, applied forces, mocap,
    qacc_warmstart): what the next physics call starts from, less writes not yet pushed."""
    return self._batch.bind("state").copy()

  def bare_step_rate(self, steps: int, nstep: int) -> float:
    """Env steps per second of a bare batch of the physics model: the envs' current states,
    the same threads, `steps` calls of ``Batch.step(nstep=nstep)`` under the current controls
    (per-env model rows not copied: the template's), nothing else. The physics limit of the
    robot and its contact model on this machine (`faststair bench env`)."""
    stepped = copy.copy(self._physics_model)
    stepped.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    bare = mjbatch.Batch(stepped, self.num_envs, num_threads=self._batch.num_threads)
    bare.bind("state")[:] = self._batch.bind("state")
    bare.step(nstep=nstep)  # warm-up: the workers' data
    t0 = time.perf_counter()
    for _ in range(steps):
      bare.step(nstep=nstep)
    return self.num_envs * steps / (time.perf_counter() - t0)

  # Sync between the torch mirrors and C.

  def _pull(self, name: str) -> None:
    """Copy field `name` of every env from the batch into its mirror."""
    t0 = time.perf_counter()
    np.copyto(self._np[name], self._bound[name])
    self._stale.discard(name)
    self.phase_s["sync"] += time.perf_counter() - t0

  def _pull_all(self) -> None:
    for name in list(self._stale):
      self._pull(name)

  def _push(self) -> None:
    """Copy the mirrors of the input fields and model rows into the batch, which writes C
    only where an element changed. A stale mirror was not read since the last physics call,
    hence not written, and is skipped (its old values would overwrite the new state)."""
    t0 = time.perf_counter()
    for f in self._inputs:
      if f not in self._stale:
        np.copyto(self._bound[f], self._np[f])
    for rows, mirror in self._model_rows:
      np.copyto(rows, mirror)
    self.phase_s["sync"] += time.perf_counter() - t0

  def _after_physics(self) -> None:
    self._stale.update(DERIVED_FIELDS + STATE_FIELDS + ("time",))
    self._pull("sensordata")

  def _physics(self, call) -> None:
    t0 = time.perf_counter()
    call()
    self.phase_s["physics"] += time.perf_counter() - t0

  # mjlab's Simulation interface.

  def create_graph(self) -> None:
    """No CUDA graphs on the CPU."""

  def expand_model_fields(self, fields: tuple[str, ...]) -> None:
    if "geom_dataid" in fields and self._physics_model is not self._mj_model:
      raise ValueError(
        "model.geom_dataid per env: the MuJoCo C engine's physics model has no visual meshes, "
        "so mjlab's mesh ids do not apply to it; run this task on --engine mjlab"
      )
    super().expand_model_fields(fields)
    n = self.num_envs
    rows = []
    for f in sorted(self._expanded_fields):
      mirror = getattr(self._wp_model, f).numpy().reshape(n, -1)
      if mirror.shape[1] > 0:  # the G1 has no tendons
        rows.append((_rows(self._batch.expand(f, np.float32), n, f), mirror))
    self._model_rows = rows

  def recompute_constants(self, level) -> None:
    """mjlab's `set_const` on the per-env rows (MuJoCo Warp's constants, which the batch's rows
    then copy); it runs kinematics on the mirrors at qpos0, so the mirrors are synced first.
    `set_const` also writes model fields mjlab does not expand; one it changed would not reach
    the batch, so that is an error naming it."""
    self._pull_all()
    super().recompute_constants(level)
    for f in UNPATCHED_CONST_FIELDS:
      template = getattr(self._mj_model, f).ravel()
      if template.size == 0:
        continue
      now = getattr(self._wp_model, f).numpy().reshape(-1, template.size)
      if not np.allclose(now, template[None], rtol=1e-5, atol=1e-7):
        raise ValueError(
          f"domain randomisation changed model.{f} through set_const, which the MuJoCo C "
          "engine does not carry into its models; run this task on --engine mjlab"
        )

  def forward(self) -> None:
    self._push()
    self._physics(self._batch.forward)
    self._after_physics()

  def step(self) -> None:
    with self.nan_guard.watch(self.data):
      self._push()
      self._physics(self._batch.step)
      self._after_physics()

  def reset(self, env_ids: torch.Tensor | None = None) -> None:
    """mjlab's reset of the mirrors (state to the model's defaults; derived fields kept, as
    MuJoCo Warp keeps them) and ``Batch.reset`` (``mj_resetData``) of the envs in C."""
    self._pull_all()
    super().reset(env_ids)
    ids = None if env_ids is None else np.unique(env_ids.cpu().numpy().ravel())
    self._push()  # the other envs' pending writes are theirs, not the reset's
    self._physics(lambda: self._batch.reset(ids))
    # The batch's reset ends in a forward of the reset state: its derived rows are fresh, but
    # the mirrors keep theirs until the next forward, as on MuJoCo Warp.
    for f in STATE_FIELDS + ("time",):
      self._pull(f)

  def set_sensor_context(self, ctx) -> None:
    if ctx.has_cameras:
      raise FastStairInputError("camera sensors run on the mjlab engine only (--engine mjlab)")
    mujoco.mj_forward(self._mj_model, self._mj_data)
    casters = []
    for sensor in ctx.raycast_sensors:
      if not _casts_straight_down(sensor):
        raise FastStairInputError(
          f"ray-cast sensor {sensor.cfg.name!r}: the MuJoCo C engine casts vertical rays onto "
          "static terrain only (the camera-perception variant runs on --engine mjlab)"
        )
      groups = sensor.cfg.include_geom_groups
      groups = tuple(range(6)) if groups is None else tuple(groups)
      casters.append((sensor, StaticTerrainCaster(self._mj_model, self._mj_data, groups)))
    self._sensor_context = ctx
    self._casters = casters

  def sense(self) -> None:
    """mjlab's ``prepare()`` (world rays from this step's frame poses), the static-terrain cast
    into each sensor's hit buffers (where MuJoCo Warp's ray kernel writes them), ``finalize()``."""
    if self._sensor_context is None:
      return
    ctx = self._sensor_context
    ctx.prepare()
    t0 = time.perf_counter()
    for sensor, caster in self._casters:
      dist, geom, normal = caster.cast_down(sensor._cached_world_origins, sensor.cfg.max_distance)
      wp.to_torch(sensor._ray_dist).copy_(dist)
      wp.to_torch(sensor._ray_geomid).copy_(geom)
      wp.to_torch(sensor._ray_normal).view(normal.shape).copy_(normal)
    self.phase_s["rays"] += time.perf_counter() - t0
    ctx.finalize()

  def close(self) -> None:
    """Nothing to release: the batch's threads end with it."""


def _rows(array: np.ndarray, n: int, name: str) -> np.ndarray:
  """`array` (a batch binding, ``[n, ...]``) as ``[n, size]`` without a copy: writes through
  it must reach the batch, or a RuntimeError naming the field."""
  flat = array.reshape(n, -1)
  if flat.size and not np.shares_memory(flat, array):
    raise RuntimeError(f"the batch's {name} has no row view (shape {array.shape})")
  return flat


def _casts_straight_down(sensor: RayCastSensor) -> bool:
  """Every ray of `sensor` points along world -z (a downward pattern, yaw- or world-aligned)."""
  down = sensor._local_directions[:, 2] < -1.0 + 1e-6
  return bool(down.all()) and sensor.cfg.ray_alignment in ("yaw", "world")


def _holds_arrays(value) -> bool:
  """`value` is a Warp array or a struct with Warp-array attributes."""
  if isinstance(value, wp.array):
    return True
  return hasattr(value, "__dict__") and any(
    isinstance(getattr(value, a, None), wp.array) for a in dir(value) if not a.startswith("_")
  )
