"""A `faststair bench env` result as a type (`BenchEnvResult`): written and read back equal, in
the layout the bench has always written; a missing or malformed field is an error naming the
file and the field; `faststair chunk run --bench` reads it through the type."""

from __future__ import annotations

import dataclasses
import json

import pytest

from faststair.rl.bench_result import BenchEnvResult, G1Throughput, PeerThroughput, TaskThroughput
from faststair.rl.chunk import ChunkRunArgs, _read_bench

PHASES = {"physics": 9.0, "sync": 1.5, "rays": 2.0, "managers": 6.5}
G1_MJLAB = BenchEnvResult(
  device="cuda:0",
  num_envs=4096,
  robot="g1",
  engine="mjlab",
  tasks={
    "Mjlab-Velocity-Rough-Unitree-G1": TaskThroughput(
      engine="mjlab", env_steps_per_s=300000.0, ms_per_step=13.6
    ),
    "FastStair-Pretrain-G1": TaskThroughput(
      engine="mjlab", env_steps_per_s=240000.0, ms_per_step=17.0, planner_ms_per_step=0.8
    ),
  },
  ratio=0.8,
)
OLI_MUJOCO = BenchEnvResult(
  device="cpu",
  num_envs=16,
  robot="oli",
  engine="mujoco",
  threads=2,
  tasks={
    "FastStair-Velocity-Rough-OLI": TaskThroughput(
      engine="mjlab", env_steps_per_s=146.0, ms_per_step=109.0
    ),
    "FastStair-Pretrain-OLI": TaskThroughput(
      engine="mjlab", env_steps_per_s=126.0, ms_per_step=127.0, planner_ms_per_step=1.3
    ),
    "FastStair-Pretrain-OLI (mujoco)": TaskThroughput(
      engine="mujoco",
      env_steps_per_s=840.0,
      ms_per_step=19.0,
      phase_ms_per_step=PHASES,
      memory_gib=0.25,
      planner_ms_per_step=1.1,
    ),
  },
  ratio=126.0 / 146.0,
  engine_ratio=840.0 / 126.0,
  g1=G1Throughput(
    tasks={
      "FastStair-Pretrain-G1": TaskThroughput(
        engine="mjlab", env_steps_per_s=122.0, ms_per_step=131.0, planner_ms_per_step=1.29
      ),
    },
    ratio=0.87,
    engine_ratio=6.5,
    faststair_throughput_vs_g1=126.0 / 122.0,
  ),
)


WITH_ENVPOOL = dataclasses.replace(
  OLI_MUJOCO,
  g1=None,
  actions="policy",
  envpool=PeerThroughput(
    task="G1JoystickFlatTerrain-v1", env_steps_per_s=1400.0, ms_per_step=11.4, memory_gib=0.5
  ),
  envpool_ratio=840.0 / 1400.0,
)


@pytest.mark.parametrize(
  "result", [G1_MJLAB, OLI_MUJOCO, WITH_ENVPOOL], ids=["g1-mjlab", "oli-mujoco", "envpool"]
)
def test_the_file_round_trips(result, tmp_path):
  path = result.write(tmp_path / "out" / "bench_env.json")
  assert BenchEnvResult.read(path) == result
  # The layout earlier runs wrote (and chunk.json's "bench" holds): flat, the optional fields
  # only when they apply, in this order.
  d = json.loads(path.read_text())
  on_c = result.engine == "mujoco"
  top = ["device", "num_envs", "robot", "engine", *(["threads"] if on_c else []), "tasks", "ratio"]
  top += (["engine_ratio"] if on_c else []) + (["g1"] if result.g1 is not None else [])
  top += ["actions"] if result.actions != "zero" else []
  top += ["envpool", "envpool_ratio"] if result.envpool is not None else []
  assert list(d) == top
  ours = d["tasks"][f"FastStair-Pretrain-{result.robot.upper()}"]
  assert list(ours) == ["engine", "env_steps_per_s", "ms_per_step", "planner_ms_per_step"]


def test_the_envpool_anchor_comes_with_its_ratio_on_the_mujoco_engine():
  with pytest.raises(ValueError, match="envpool and envpool_ratio come together"):
    dataclasses.replace(WITH_ENVPOOL, envpool_ratio=None)
  with pytest.raises(ValueError, match="mujoco engine"):
    dataclasses.replace(G1_MJLAB, envpool=WITH_ENVPOOL.envpool, envpool_ratio=1.0)


def test_the_planner_time_is_the_stair_task_on_mjlab():
  # The velocity task has no planner; the first task that times it is the stair task on mjlab.
  assert OLI_MUJOCO.planner_ms_per_step == 1.3
  no_planner = {k: v for k, v in G1_MJLAB.tasks.items() if v.planner_ms_per_step is None}
  assert BenchEnvResult(**{**vars(G1_MJLAB), "tasks": no_planner}).planner_ms_per_step is None


@pytest.mark.parametrize(
  ("path", "message"),
  [
    (("num_envs",), "the field 'num_envs' is missing"),
    (("engine",), "the field 'engine' is missing"),
    (("tasks", "FastStair-Pretrain-OLI", "ms_per_step"), "'tasks.FastStair-Pretrain-OLI.ms_per"),
    (("g1", "faststair_throughput_vs_g1"), "the field 'g1.faststair_throughput_vs_g1' is missing"),
    (("threads",), "threads is written with the mujoco engine and only then; this run's is muj"),
  ],
)
def test_a_missing_field_names_the_file_and_the_field(path, message, tmp_path):
  d = OLI_MUJOCO.to_json()
  *parents, leaf = path
  at = d
  for key in parents:
    at = at[key]
  del at[leaf]
  (tmp_path / "bench.json").write_text(json.dumps(d))
  with pytest.raises(ValueError, match=r"bench\.json: .*" + message):
    BenchEnvResult.read(tmp_path / "bench.json")


@pytest.mark.parametrize(
  ("field", "value", "message"),
  [
    ("engine", "warp", r"engine must be one of \['mjlab', 'mujoco'\], got 'warp'"),
    ("num_envs", 0, r"num_envs must be an integer >= 1, got 0"),
    ("ratio", "fast", r"ratio must be a number, got 'fast'"),
    ("tasks", [], r"tasks must be a JSON object, got a list"),
  ],
)
def test_a_malformed_field_names_the_file_and_the_field(field, value, message, tmp_path):
  (tmp_path / "bench.json").write_text(json.dumps(G1_MJLAB.to_json() | {field: value}))
  with pytest.raises(ValueError, match=r"bench\.json: " + message):
    BenchEnvResult.read(tmp_path / "bench.json")


def test_a_chunk_reads_its_bench_through_the_type(tmp_path):
  path = G1_MJLAB.write(tmp_path / "bench_env.json")
  args = ChunkRunArgs(stage="pretrain", minutes=1, num_envs=4096, bench=path)
  assert _read_bench(path, args) == G1_MJLAB
  with pytest.raises(ValueError, match=r"timed g1 at 4096 envs, this chunk trains g1 at 8"):
    _read_bench(path, ChunkRunArgs(stage="pretrain", minutes=1, num_envs=8, bench=path))
  (tmp_path / "cut.json").write_text(json.dumps(G1_MJLAB.to_json() | {"tasks": {"x": {}}}))
  with pytest.raises(ValueError, match=r"--bench: .*cut\.json: the field 'tasks.x.engine' is"):
    _read_bench(tmp_path / "cut.json", args)
  with pytest.raises(FileNotFoundError, match=r"--bench: .*result not found: .*gone\.json"):
    _read_bench(tmp_path / "gone.json", args)
