"""The result of one `faststair bench env` run (its ``--out`` JSON), as one type.

`faststair bench env` (`faststair.bench.env`) writes it; `faststair chunk run --bench`
(`faststair.rl.chunk`) reads it and folds it into the chunk's report. It lives here, in the
layer below both, because rl sits below bench (tests/test_layers.py). The file::

  {"device", "num_envs", "robot", "engine", "threads" (the MuJoCo C engine only),
   "tasks": {task id: {"engine", "env_steps_per_s", "ms_per_step",
                       "phase_ms_per_step" (the MuJoCo C engine), "planner_ms_per_step"
                       (a task with the foothold planner), "memory_gib",
                       "ppo_samples_per_s", "ppo_iteration_ms" (the stair task, with
                       --ppo-iterations)}},
   "ratio", "engine_ratio" (the MuJoCo C engine only),
   "ppo_engine_ratio" (the MuJoCo C engine, with --ppo-iterations),
   "g1": {"tasks", "ratio", "engine_ratio", "faststair_throughput_vs_g1"} (a robot other
         than the G1, timed beside it),
   "actions" ("policy"; absent: zero actions, as every earlier run),
   "envpool": {"task", "env_steps_per_s", "ms_per_step", "memory_gib"}, "envpool_ratio"
         (the MuJoCo C engine with EnvPool installed: its Playground G1 at the same N)}
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from faststair.engines import ENGINE_NAMES, EngineName
from faststair.utils.fields import FieldError, Fields, read_json, reading
from faststair.utils.io import write_json_atomic


@dataclass(kw_only=True, frozen=True)
class TaskThroughput:
  """One task's timing."""

  engine: EngineName
  env_steps_per_s: float
  ms_per_step: float
  """Wall time of one step of every env [ms]."""
  phase_ms_per_step: Mapping[str, float] | None = None
  """The step split into phases (physics, sync, rays, managers) [ms]: the MuJoCo C engine
  only, else None."""
  planner_ms_per_step: float | None = None
  """The foothold planner's call alone, CUDA-synchronised [ms]; None for a task without it."""
  memory_gib: float | None = None
  """Resident host memory the task added to the process, from just before its env was built
  to the end of its timed steps [GiB] (the earlier tasks' freed memory handed back to the OS
  first); None where the process's RSS cannot be read."""
  ppo_samples_per_s: float | None = None
  """Env steps per second of wall time over whole PPO iterations of stage 1 on this task and
  engine (rollout and update, as `faststair train` runs them; the median of every iteration
  but the first); None where not timed (``--ppo-iterations 0``, or mjlab's velocity task)."""
  ppo_iteration_ms: Mapping[str, float] | None = None
  """One whole PPO iteration split into phases [ms], the mean of every iteration but the
  first: ``act`` (the policy), ``env`` (the env steps; on the MuJoCo C engine split further
  into ``env.sync``, ``env.physics``, ``env.rays`` and ``env.managers``, the rest of the step),
  ``storage`` (the transitions and the logger's sums), ``returns``, ``update`` and ``other``
  (rsl_rl's log, the hooks, the checkpoints: the rest of the iteration's wall time, so the
  phases add up to it). None where not timed, as `ppo_samples_per_s`."""
  physics_limit_env_steps_per_s: float | None = None
  """The MuJoCo C engine only: env steps per second of a bare mjbatch batch of the task's own
  physics model at the same N and threads, from the envs' states after the timed steps, one
  control step a call (``Batch.step(nstep=decimation)``, no managers, sync or rays): the limit
  for this robot and contact model."""

  def to_json(self) -> dict[str, Any]:
    out: dict[str, Any] = {
      "engine": self.engine,
      "env_steps_per_s": self.env_steps_per_s,
      "ms_per_step": self.ms_per_step,
    }
    if self.phase_ms_per_step is not None:
      out["phase_ms_per_step"] = dict(self.phase_ms_per_step)
    if self.planner_ms_per_step is not None:
      out["planner_ms_per_step"] = self.planner_ms_per_step
    if self.memory_gib is not None:
      out["memory_gib"] = self.memory_gib
    if self.ppo_samples_per_s is not None:
      out["ppo_samples_per_s"] = self.ppo_samples_per_s
    if self.ppo_iteration_ms is not None:
      out["ppo_iteration_ms"] = dict(self.ppo_iteration_ms)
    if self.physics_limit_env_steps_per_s is not None:
      out["physics_limit_env_steps_per_s"] = self.physics_limit_env_steps_per_s
    return out

  @classmethod
  def from_json(cls, f: Fields) -> TaskThroughput:
    return cls(
      engine=f.choice("engine", ENGINE_NAMES),
      env_steps_per_s=f.number("env_steps_per_s"),
      ms_per_step=f.number("ms_per_step"),
      phase_ms_per_step=_numbers(f, "phase_ms_per_step"),
      planner_ms_per_step=(f.number("planner_ms_per_step") if "planner_ms_per_step" in f else None),
      memory_gib=f.number("memory_gib") if "memory_gib" in f else None,
      ppo_samples_per_s=f.number("ppo_samples_per_s") if "ppo_samples_per_s" in f else None,
      ppo_iteration_ms=_numbers(f, "ppo_iteration_ms"),
      physics_limit_env_steps_per_s=_optional(f, "physics_limit_env_steps_per_s"),
    )


@dataclass(kw_only=True, frozen=True)
class PeerThroughput:
  """A peer simulator's timing at the same N, threads and actions (an anchor, no FastStair
  task)."""

  task: str
  """The peer's task id (EnvPool's ``G1JoystickFlatTerrain-v1``)."""
  env_steps_per_s: float
  ms_per_step: float
  """Wall time of one step of every env [ms]."""
  memory_gib: float | None = None
  """Resident host memory the peer added to the process [GiB]; None where unreadable."""

  def to_json(self) -> dict[str, Any]:
    out: dict[str, Any] = {
      "task": self.task,
      "env_steps_per_s": self.env_steps_per_s,
      "ms_per_step": self.ms_per_step,
    }
    if self.memory_gib is not None:
      out["memory_gib"] = self.memory_gib
    return out

  @classmethod
  def from_json(cls, f: Fields) -> PeerThroughput:
    return cls(
      task=f.text("task"),
      env_steps_per_s=f.number("env_steps_per_s"),
      ms_per_step=f.number("ms_per_step"),
      memory_gib=_optional(f, "memory_gib"),
    )


ACTION_KINDS = ("zero", "policy")
"""`faststair bench env --actions`: the default pose, or the recipe's fresh policy's draws."""


def _optional(f: Fields, name: str) -> float | None:
  return f.number(name) if name in f else None


def _numbers(f: Fields, name: str) -> dict[str, float] | None:
  """The object `name` of numbers by key, or None where the file has none."""
  if name not in f:
    return None
  obj = f.obj(name)
  return {k: obj.number(k) for k in obj.keys()}


def _tasks(f: Fields) -> dict[str, TaskThroughput]:
  tasks = f.obj("tasks")
  return {name: TaskThroughput.from_json(tasks.obj(name)) for name in tasks.keys()}


@dataclass(kw_only=True, frozen=True)
class RobotThroughput:
  """One robot's tasks: mjlab's rough velocity task, FastStair's stair task on mjlab and, with
  the MuJoCo C engine, the stair task on it."""

  tasks: Mapping[str, TaskThroughput]
  """Task id -> its timing, in the order timed."""
  ratio: float
  """FastStair / the velocity task, env-steps/s, both on mjlab."""
  engine_ratio: float | None = None
  """FastStair on the MuJoCo C engine / on mjlab, env-steps/s; None on mjlab alone."""
  ppo_engine_ratio: float | None = None
  """The same over whole PPO iterations (`TaskThroughput.ppo_samples_per_s`); None unless
  both engines' iterations were timed."""

  def _json(self) -> dict[str, Any]:
    out: dict[str, Any] = {
      "tasks": {name: t.to_json() for name, t in self.tasks.items()},
      "ratio": self.ratio,
    }
    if self.engine_ratio is not None:
      out["engine_ratio"] = self.engine_ratio
    if self.ppo_engine_ratio is not None:
      out["ppo_engine_ratio"] = self.ppo_engine_ratio
    return out


@dataclass(kw_only=True, frozen=True)
class G1Throughput(RobotThroughput):
  """The G1's tasks, timed beside another robot's."""

  faststair_throughput_vs_g1: float
  """The other robot's stair task / the G1's, env-steps/s."""

  def to_json(self) -> dict[str, Any]:
    return self._json() | {"faststair_throughput_vs_g1": self.faststair_throughput_vs_g1}

  @classmethod
  def from_json(cls, f: Fields) -> G1Throughput:
    return cls(
      tasks=_tasks(f),
      ratio=f.number("ratio"),
      engine_ratio=f.number("engine_ratio") if "engine_ratio" in f else None,
      ppo_engine_ratio=_optional(f, "ppo_engine_ratio"),
      faststair_throughput_vs_g1=f.number("faststair_throughput_vs_g1"),
    )


@dataclass(kw_only=True, frozen=True)
class BenchEnvResult(RobotThroughput):
  """What one `faststair bench env` run timed: its robot's tasks (`RobotThroughput`'s fields)
  and the set-up they share."""

  device: str
  num_envs: int
  robot: str
  engine: EngineName
  """The engine ``--engine`` resolved to."""
  threads: int | None = None
  """The MuJoCo C engine's threads; None on mjlab."""
  g1: G1Throughput | None = None
  """The G1's tasks, for a robot other than the G1 (``--beside-g1``); else None."""
  actions: Literal["zero", "policy"] = "zero"
  """The actions every task was stepped with (`ACTION_KINDS`)."""
  envpool: PeerThroughput | None = None
  """EnvPool's MuJoCo Playground G1 at the same N, threads and actions (the MuJoCo C engine
  with the ``peers`` extra installed); else None."""
  envpool_ratio: float | None = None
  """The stair task on the MuJoCo C engine / EnvPool's G1, env-steps/s; None without it."""

  def __post_init__(self) -> None:
    # The MuJoCo C engine's fields come with it and only with it.
    on_c = self.engine == "mujoco"
    fields = [("threads", self.threads), ("engine_ratio", self.engine_ratio)]
    if self.g1 is not None:
      fields.append(("g1.engine_ratio", self.g1.engine_ratio))
    for name, value in fields:
      if on_c != (value is not None):
        raise FieldError(
          f"{name} is written with the mujoco engine and only then; this run's is {self.engine}"
        )
    if (self.envpool is None) != (self.envpool_ratio is None) or (self.envpool and not on_c):
      raise FieldError("envpool and envpool_ratio come together, with the mujoco engine")

  @property
  def planner_ms_per_step(self) -> float | None:
    """The planner's ms per step of the first task that times it (the stair task on mjlab);
    None if none does."""
    timed = (t.planner_ms_per_step for t in self.tasks.values())
    return next((ms for ms in timed if ms is not None), None)

  # --- the file ----------------------------------------------------------------------------
  def to_json(self) -> dict[str, Any]:
    out: dict[str, Any] = {
      "device": self.device,
      "num_envs": self.num_envs,
      "robot": self.robot,
      "engine": self.engine,
    }
    if self.threads is not None:
      out["threads"] = self.threads
    out |= self._json()
    if self.g1 is not None:
      out["g1"] = self.g1.to_json()
    if self.actions != "zero":  # earlier runs, which record none, stepped zero actions
      out["actions"] = self.actions
    if self.envpool is not None:
      out["envpool"] = self.envpool.to_json()
      out["envpool_ratio"] = self.envpool_ratio
    return out

  @classmethod
  def from_json(cls, d: Any, source: Path | str = "bench_env.json") -> BenchEnvResult:
    """The result in `d` (a parsed bench env JSON); a missing or malformed field is an error
    naming `source` and the field."""
    with reading(source):
      f = Fields(d)
      return cls(
        device=f.text("device"),
        num_envs=f.integer("num_envs", minimum=1),
        robot=f.text("robot"),
        engine=f.choice("engine", ENGINE_NAMES),
        threads=f.integer("threads", minimum=1) if "threads" in f else None,
        tasks=_tasks(f),
        ratio=f.number("ratio"),
        engine_ratio=f.number("engine_ratio") if "engine_ratio" in f else None,
        ppo_engine_ratio=_optional(f, "ppo_engine_ratio"),
        g1=G1Throughput.from_json(f.obj("g1")) if "g1" in f else None,
        actions=f.choice("actions", ACTION_KINDS) if "actions" in f else "zero",
        envpool=PeerThroughput.from_json(f.obj("envpool")) if "envpool" in f else None,
        envpool_ratio=_optional(f, "envpool_ratio"),
      )

  def write(self, path: Path) -> Path:
    """Write the result to `path` (``--out``) atomically; returns it."""
    path = Path(path)
    write_json_atomic(path, self.to_json())
    return path

  @classmethod
  def read(cls, path: Path) -> BenchEnvResult:
    """The result in a `faststair bench env` JSON file."""
    return cls.from_json(read_json(path, "`faststair bench env` result"), path)
