"""FastStairRunner's resume state: the terrain curriculum and the progress rows."""

import math
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch

from faststair.rl.progress import ProgressRow, append_row, read_progress, restart_at
from faststair.rl.runner import FastStairRunner


def _fake_runner(levels, types, rows=10):
  resets, curriculum = [], []

  class Curriculum:
    def compute(self, env_ids=None):
      curriculum.append(env_ids)

  env = SimpleNamespace(
    curriculum_manager=Curriculum(), reset=lambda: resets.append(True), common_step_counter=0
  )
  origins = torch.arange(rows * 2 * 3, dtype=torch.float).reshape(rows, 2, 3)
  env.scene = SimpleNamespace(
    terrain=SimpleNamespace(
      terrain_origins=origins,
      terrain_levels=torch.tensor(levels),
      terrain_types=torch.tensor(types),
      env_origins=torch.zeros(len(levels), 3),
    )
  )
  runner = SimpleNamespace(env=SimpleNamespace(unwrapped=env))
  return runner, env, resets, curriculum


def test_terrain_levels_come_back_and_the_robots_move_there():
  runner, env, resets, curriculum = _fake_runner([0, 0, 0, 0], [0, 0, 1, 1])
  saved = torch.tensor([3, 7, 2, 9], dtype=torch.int16)
  FastStairRunner._restore_terrain_levels(runner, saved, torch.tensor([0, 0, 1, 1]))
  terrain = env.scene.terrain
  assert terrain.terrain_levels.tolist() == [3, 7, 2, 9]
  assert torch.equal(terrain.env_origins, terrain.terrain_origins[[3, 7, 2, 9], [0, 0, 1, 1]])
  # The robots are reset onto the restored origins; the env has not stepped, so mjlab's
  # curriculum holds the levels on that reset (it would count the jump as distance walked).
  assert resets == [True] and curriculum == []


def test_a_reset_that_moves_the_restored_levels_is_caught():
  """The restore relies on mjlab's curriculum holding the levels on a reset before the first
  step; were that to change, every env would silently move a level: refused instead."""
  runner, env, _, _ = _fake_runner([0, 0], [0, 1])

  def promoting_reset():
    env.scene.terrain.terrain_levels += 1

  env.reset = promoting_reset
  with pytest.raises(RuntimeError, match="moved them"):
    FastStairRunner._restore_terrain_levels(runner, torch.tensor([3, 4]), torch.tensor([0, 1]))


def test_terrain_levels_are_restored_into_a_fresh_env_only():
  runner, env, resets, _ = _fake_runner([0, 0], [0, 1])
  env.common_step_counter = 24
  with pytest.raises(RuntimeError, match="fresh env only"):
    FastStairRunner._restore_terrain_levels(runner, torch.tensor([3, 4]), torch.tensor([0, 1]))
  assert resets == [] and env.scene.terrain.terrain_levels.tolist() == [0, 0]


def test_another_number_of_envs_draws_levels_of_its_own_terrain_type():
  runner, env, _, _ = _fake_runner([0] * 6, [0, 0, 0, 1, 1, 1])
  saved_types = torch.tensor([0, 0, 1, 1])
  FastStairRunner._restore_terrain_levels(runner, torch.tensor([4, 5, 8, 9]), saved_types)
  levels = env.scene.terrain.terrain_levels.tolist()
  assert set(levels[:3]) <= {4, 5} and set(levels[3:]) <= {8, 9}


def test_a_changed_terrain_grid_keeps_the_fresh_levels(capsys):
  runner, env, resets, _ = _fake_runner([1, 2], [0, 1], rows=5)
  FastStairRunner._restore_terrain_levels(runner, torch.tensor([7, 1]), torch.tensor([0, 1]))
  assert env.scene.terrain.terrain_levels.tolist() == [1, 2] and resets == []
  assert "terrain grid changed" in capsys.readouterr().out


def _row(it: int) -> ProgressRow:
  nan = math.nan
  return ProgressRow(
    iteration=it, env_steps=96 * (it + 1), train_s=float(it), env_steps_per_s=40.0,
    mean_reward=nan, mean_episode_s=1.0, terrain_level=0.5, foothold_r=0.3, planner_ms=1.0,
    value_loss=1.0, surrogate_loss=0.0, entropy=40.0, learning_rate=1e-3, action_std=1.0,
    gpu_mem_peak_mib=nan, gpu_mem_used_mib=nan, time="2026-12-16T00:00:00Z",
    episodes_ended=12.0, time_out_ratio=0.25, collect_s=2.0, learn_s=0.5,
  )  # fmt: skip


def test_progress_rows_continue_and_a_redo_replaces_the_tail(tmp_path):
  path = tmp_path / "progress.csv"
  for it in range(4):
    append_row(path, _row(it))
  # A resume from the iteration-1 checkpoint redoes 2 and 3: no duplicate rows.
  restart_at(path, 2)
  assert [r.iteration for r in read_progress(path)] == [0, 1]
  append_row(path, _row(2))
  rows = read_progress(path)
  assert [r.iteration for r in rows] == [0, 1, 2]
  assert math.isnan(rows[0].mean_reward) and rows[2].env_steps == 288
  # A row with more cells than the header (a hand edit, two rows run together) is named.
  lines = path.read_text().splitlines()
  path.write_text("\n".join([*lines[:2], lines[2] + ",7,8", *lines[3:]]) + "\n")
  with pytest.raises(ValueError, match=r"progress.csv, line 3: a malformed row \(2 cells beyond"):
    read_progress(path)
  path.write_text("it,reward\n0,1\n")
  with pytest.raises(ValueError, match="not a FastStair progress file"):
    read_progress(path)


@pytest.mark.parametrize("lacks", [4, 2], ids=["before-terminations", "before-phase-times"])
def test_a_progress_file_from_before_the_newer_columns_reads_and_continues(tmp_path, lacks):
  path = tmp_path / "progress.csv"
  row = _row(0)
  header = ProgressRow.columns()[:-lacks]
  path.write_text(",".join(header) + "\n" + ",".join(str(getattr(row, c)) for c in header) + "\n")
  (old,) = read_progress(path)
  assert old.iteration == 0 and old.env_steps == 96
  assert math.isnan(old.collect_s) and math.isnan(old.learn_s)
  assert math.isnan(old.time_out_ratio) == (lacks == 4)
  # A resume rewrites it with the full header before appending rows that have the columns.
  restart_at(path, 1)
  append_row(path, _row(1))
  assert path.read_text().splitlines()[0] == ",".join(ProgressRow.columns())
  rows = read_progress(path)
  assert [r.iteration for r in rows] == [0, 1] and rows[1].collect_s == 2.0
  assert math.isnan(rows[0].learn_s) and rows[1].time_out_ratio == 0.25


def test_a_full_disk_is_named_and_loses_nothing(tmp_path, monkeypatch):
  import errno

  from mjlab.rl import MjlabOnPolicyRunner

  def short_write(self, path, infos=None):
    Path(path).write_bytes(b"partial")
    raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 64 vs 38")

  monkeypatch.setattr(MjlabOnPolicyRunner, "save", short_write)
  runner = FastStairRunner.__new__(FastStairRunner)  # no env: only save's own logic runs
  runner.alg = SimpleNamespace(learning_rate=1e-3)
  runner.env_steps, runner.train_s = 0, 0.0
  runner.env = SimpleNamespace(unwrapped=SimpleNamespace(scene=SimpleNamespace(terrain=None)))
  (tmp_path / "model_0.pt").write_bytes(b"earlier")
  with pytest.raises(OSError, match="no space left on device writing .*model_1.pt") as e:
    FastStairRunner.save(runner, str(tmp_path / "model_1.pt"))
  assert e.value.errno == errno.ENOSPC
  assert sorted(p.name for p in tmp_path.iterdir()) == ["model_0.pt"]  # no temporary left


def test_the_hooked_loop_learns_exactly_as_rsl_rls_loop(point_runner):
  """`FastStairRunner.learn` re-states rsl_rl's loop to add hook points: from the same seeds,
  the weights after three iterations are bit-identical to rsl_rl's own ``learn``'s."""
  from rsl_rl.runners import OnPolicyRunner

  ours, theirs = point_runner(), point_runner()
  torch.manual_seed(1)
  ours.learn(3)
  torch.manual_seed(1)
  OnPolicyRunner.learn(theirs, 3)
  a, b = ours.alg.actor.state_dict(), theirs.alg.actor.state_dict()
  assert a.keys() == b.keys()
  assert all(torch.equal(a[k], b[k]) for k in a)
  assert not torch.equal(a["mlp.0.weight"], point_runner().alg.actor.state_dict()["mlp.0.weight"])
  assert ours.env_steps == 3 * 4 * 6 and ours.current_learning_iteration == 2


def test_hooks_run_in_order_and_a_stop_writes_that_iterations_checkpoint(tmp_path, point_runner):
  from faststair.rl.runner import RunnerHook

  calls, ended = [], []

  class Recorder(RunnerHook):
    def on_iteration(self, runner, iteration):
      calls.append(("iteration", iteration.it, runner.env_steps))
      ended.append((iteration.episodes_ended, iteration.time_outs))

    def should_stop(self, runner, iteration):
      calls.append(("stop?", iteration.it))
      return iteration.it == 3

    def on_checkpoint(self, runner, path):
      calls.append(("checkpoint", path.name))

  runner = point_runner(str(tmp_path), hooks=[Recorder()])
  runner.learn(10)
  assert calls == [
    ("iteration", 0, 24), ("checkpoint", "model_0.pt"), ("stop?", 0),
    ("iteration", 1, 48), ("stop?", 1),
    ("iteration", 2, 72), ("checkpoint", "model_2.pt"), ("stop?", 2),
    ("iteration", 3, 96), ("stop?", 3), ("checkpoint", "model_3.pt"),
  ]  # fmt: skip
  assert runner.stopped_at == 3
  # 5-step episodes, 4 steps per iteration, 6 envs: they end (by time-out) at steps 5, 10, 15.
  assert ended == [(0, 0), (6, 6), (6, 6), (6, 6)]
  assert sorted(p.name for p in tmp_path.glob("model_*.pt")) == [
    "model_0.pt", "model_2.pt", "model_3.pt"
  ]  # fmt: skip


def test_the_budget_stops_when_one_more_iteration_and_a_save_would_overrun():
  import time

  from faststair.rl.hooks import BudgetHook
  from faststair.rl.runner import Iteration

  def iteration(collect_s):
    return Iteration(
      it=0, start_it=0, total_it=9, collect_s=collect_s, learn_s=2.0, env_steps=1, loss={},
      learning_rate=1e-3, episodes_ended=0, time_outs=0,
    )  # fmt: skip

  runner = SimpleNamespace(last_save_s=1.0)
  hook = BudgetHook(time.monotonic() - 100.0, budget_s=110.0)
  # 100 s spent; the next iteration and its save, x 1.5: 1.5 * (3 + 2 + 1) = 9 s fits in 10.
  assert not hook.should_stop(runner, iteration(3.0))
  # 1.5 * (4 + 2 + 1) = 10.5 s does not.
  assert hook.should_stop(runner, iteration(4.0))
  assert 100.0 <= hook.elapsed_s < 101.0


def test_iteration_phases_add_up_to_each_iterations_wall_time(point_runner):
  """`IterationPhases`: the runner's phases (rollout: act, env, storage; learning: returns,
  update), the env phase split by the engine's own clock, and ``other`` for the rest of the
  wall time between iterations (log, hooks, checkpoints)."""
  import time
  from collections import defaultdict

  from faststair.rl.hooks import IterationPhases
  from faststair.rl.runner import RunnerHook

  seen = []

  class Keep(RunnerHook):
    def on_iteration(self, runner, iteration):
      seen.append((time.perf_counter(), iteration))

  class SlowPointEnv(type(point_runner().env)):
    """Each step takes >= 4 ms, of which the engine's clock counts 3 as physics."""

    def step(self, actions):
      time.sleep(0.004)
      self.unwrapped.sim.phase_s["physics"] += 0.003
      return super().step(actions)

  phases = IterationPhases()
  runner = point_runner(hooks=[Keep(), phases])
  runner.env = SlowPointEnv()
  runner.env.unwrapped.sim = SimpleNamespace(phase_s=defaultdict(float))
  runner.learn(3)
  assert len(phases.iterations) == 3
  for (_, it), split in zip(seen, phases.iterations, strict=True):
    assert split["act"] + split["env"] + split["storage"] == pytest.approx(it.collect_s)
    assert split["returns"] + split["update"] == pytest.approx(it.learn_s)
    assert split["env"] >= 4 * 0.004  # 4 steps per iteration
    assert split["env.physics"] == pytest.approx(4 * 0.003)
    assert split["env.managers"] == pytest.approx(split["env"] - 4 * 0.003)
  assert "other" not in phases.iterations[0]  # nothing before the first is timed
  assert all(i["checkpoint"] == 0.0 for i in phases.iterations[1:])  # no log dir: no save
  for (t0, _), (t1, _), split in zip(seen, seen[1:], phases.iterations[1:], strict=False):
    assert split["other"] >= 0
    assert sum(v for k, v in split.items() if "." not in k) == pytest.approx(t1 - t0, abs=2e-3)
  mean = phases.mean_ms()
  assert mean["env.physics"] == pytest.approx(12.0) and "other" in mean
