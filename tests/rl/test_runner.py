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

  env = SimpleNamespace(curriculum_manager=Curriculum(), reset=lambda: resets.append(True))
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
  # The robots are reset onto the restored origins, without a curriculum step on that reset
  # (it would count the jump to the new origin as distance walked).
  assert resets == [True] and curriculum == []
  assert env.curriculum_manager.compute(None) is None and curriculum == [None]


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
  path.write_text("it,reward\n0,1\n")
  with pytest.raises(ValueError, match="not a FastStair progress file"):
    read_progress(path)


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
