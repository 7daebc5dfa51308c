"""A run's launches (``params/launches.json``): which launch trained which iterations."""

from dataclasses import replace
from pathlib import Path

import pytest

from faststair.rl.chunk import ChunkRunArgs
from faststair.rl.recipe import ChunkRecipe, Launch, RunLaunches
from faststair.utils.errors import FastStairInputError

RECIPE = ChunkRecipe.of(
  ChunkRunArgs(stage="pretrain", minutes=1), fresh_actor=True, precision="fp32"
)
RESUMED = RECIPE.resumed()


def _launches(*firsts: int, recipe=RESUMED) -> RunLaunches:
  return RunLaunches(
    launches=tuple(
      Launch(first_iteration=k, num_envs=8, recipe=RECIPE if k == 0 else recipe) for k in firsts
    )
  )


def test_a_resume_from_an_older_checkpoint_supersedes_the_iterations_after_it():
  # Launches at 0 and 100, then one resumed at 50 (from model_49): iterations 50.. are its.
  runs = _launches(0, 100, 50)
  assert [x.first_iteration for x in runs.training(60, 120)] == [50]
  assert [x.first_iteration for x in runs.training(10, 60)] == [0, 50]
  again = Launch(first_iteration=0, num_envs=8, recipe=replace(RECIPE, disturbance_scale=0.5))
  restarted = RunLaunches(launches=(*_launches(0).launches, again))
  (kept,) = restarted.training(0, 5)  # a fresh restart in the same directory: the later one
  assert kept is again


def test_one_recipe_per_chunk_and_the_init_options_only_from_its_start(tmp_path):
  runs = _launches(0, 40)
  assert runs.recipe_of(0, 60, tmp_path) == (RECIPE, 8)  # the fresh actor's init std kept
  assert runs.recipe_of(10, 60, tmp_path) == (RESUMED, 8)  # from the run's model_9
  other = _launches(0, 40, recipe=replace(RESUMED, disturbance_scale=0.5))
  assert other.recipe_of(40, 60, tmp_path)[0].disturbance_scale == 0.5
  with pytest.raises(FastStairInputError, match="the launch at iteration 40 changed it"):
    other.recipe_of(0, 60, tmp_path)
  more_envs = RunLaunches(launches=(runs.launches[0], replace(runs.launches[1], num_envs=16)))
  with pytest.raises(FastStairInputError, match="the launch at iteration 40 changed it"):
    more_envs.recipe_of(0, 60, tmp_path)


def test_iterations_from_before_the_record_are_named(tmp_path):
  # A run started before `train` recorded its launches, then resumed at 40 by one that does.
  runs = _launches(40)
  assert runs.first_recorded == 40 and runs.recipe_of(40, 60, tmp_path) == (RESUMED, 8)
  with pytest.raises(FastStairInputError, match=r"iterations 0-39 ran before .*to-iteration 39"):
    runs.recipe_of(0, 60, tmp_path)


def test_differences_are_spelled_as_the_command_line_takes_them():
  given = replace(
    RECIPE,
    disturbance_scale=0.5,
    walk=replace(RECIPE.walk, rough_with_level=False, feet_phase_weight=0.0),
  )
  assert RECIPE.differences(given) == [
    f"--disturbance-scale 0.5 ({RECIPE.disturbance_scale:g})",
    "--walk.feet-phase-weight 0 (5)",
    "--walk.no-rough-with-level (--walk.rough-with-level)",
  ]
  assert RECIPE.differences(RECIPE) == []


def test_a_launch_record_reads_back_and_names_a_bad_field(tmp_path):
  for launch in _launches(0, 40).launches:
    RunLaunches.append(tmp_path, launch)
  assert RunLaunches.read(tmp_path) == _launches(0, 40)
  path = RunLaunches.path(tmp_path)
  path.write_text(path.read_text().replace('"num_envs": 8', '"num_envs": 0', 1))
  with pytest.raises(FastStairInputError, match=r"launches.json: launches.0.num_envs must be"):
    RunLaunches.read(tmp_path)
  assert RunLaunches.read(tmp_path / "none") is None  # a run from before the file
  path.write_text('{"launches": []}')
  with pytest.raises(FastStairInputError, match=r"launches is empty"):
    RunLaunches.read(tmp_path)


def test_the_same_clips_by_a_relative_path_are_the_same_recipe(tmp_path, monkeypatch):
  (tmp_path / "clips").mkdir()
  monkeypatch.chdir(tmp_path)

  def of(motions: Path) -> ChunkRecipe:
    args = ChunkRunArgs(stage="amp", minutes=1, motions=motions)
    return ChunkRecipe.of(args, fresh_actor=False, precision="fp32")

  relative, absolute = of(Path("clips")), of(tmp_path / "clips")
  assert relative.motions == (tmp_path / "clips").resolve()
  assert relative.differences(absolute) == []
  other = of(Path("other"))
  assert relative.differences(other) == [f"--motions {other.motions} ({relative.motions})"]
