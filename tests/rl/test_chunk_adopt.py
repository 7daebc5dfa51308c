"""`faststair chunk adopt`: iterations that `train` ran in a run directory become the committed
stage's next chunk, only where they continue it. On the walking protocol's committed arms: the
weight-5 fork and the yaw-rate fork share their rows up to iteration 3150, where one forked
from the other."""

import shutil
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from faststair.rl.checkpoints import INFOS_KEY, load_checkpoint
from faststair.rl.chunk import ChunkAdoptArgs, adopt_run, read_reports
from faststair.rl.progress import read_progress
from faststair.rl.recipe import ChunkRecipe, Launch, RunLaunches
from faststair.tasks.walk_levers import WalkLevers
from faststair.utils.errors import FastStairInputError

ARMS = Path(__file__).resolve().parents[2] / "checkpoints" / "g1" / "walk_protocol"
FORK = 3150
"""The iteration the yaw-rate arm forked from the weight-5 arm at."""
LEVERS = dict(feet_phase_weight=5.0, phase_travel_std=0.5, penalty_curriculum=0.1)


def _args(stage_dir: Path, checkpoints: Path, **kw) -> ChunkAdoptArgs:
  walk = replace(WalkLevers.off(), rough_with_level=True, **(LEVERS | kw.pop("walk", {})))
  options = dict(engine="mujoco", disturbance_scale=0.0, init_std=1.0)
  options |= dict(update_precision="bf16", walk=walk) | kw
  return ChunkAdoptArgs(stage_dir=stage_dir, checkpoints=checkpoints, **options)


@pytest.fixture
def weight5_at_fork(tmp_path) -> Path:
  """The weight-5 arm's run as it stood at the fork: its committed weights relabelled as
  iteration 3150 with that row's counters (the bookkeeping is what is tested here)."""
  src = ARMS / "fork_phase5" / "pretrain"
  run = tmp_path / "run" / "pretrain"
  run.mkdir(parents=True)
  shutil.copy2(src / "contract.json", run)
  shutil.copy2(src / "progress.csv", run)
  shutil.copytree(src / "params", run / "params")
  (row,) = [r for r in read_progress(src / "progress.csv") if r.iteration == FORK]
  state = load_checkpoint(next(src.glob("model_*.pt")))
  state["iter"] = FORK
  state["infos"][INFOS_KEY] |= {"env_steps": row.env_steps, "train_s": row.train_s}
  torch.save(state, run / f"model_{FORK}.pt")
  return run


def test_a_lineage_is_adopted_chunk_by_chunk_and_a_sibling_is_refused(weight5_at_fork, tmp_path):
  committed = tmp_path / "checkpoints"
  adopt_run(_args(weight5_at_fork, committed, to_iteration=FORK))
  stage = committed / "pretrain"
  (first,) = read_reports(stage / "chunks.json")
  rows = read_progress(weight5_at_fork / "progress.csv")
  assert (first.first_iteration, first.last_iteration, first.resumed_from) == (0, FORK, None)
  assert first.env_steps == first.chunk_env_steps == rows[FORK].env_steps
  assert first.recipe.init_std == 1.0 and first.recipe.walk.feet_phase_weight == 5.0
  assert first.adopted_from == weight5_at_fork.as_posix() and first.device == "cpu"
  assert first.num_envs == 512  # from the run's params/env.yaml, not an option
  assert [p.name for p in stage.glob("model_*.pt")] == [f"model_{FORK}.pt"]
  assert read_progress(stage / "progress.csv")[-1].iteration == FORK

  # The yaw-rate arm continues it, with its own levers, from the committed 3150.
  yaw = ARMS / "fork_yaw" / "pretrain"
  yaw_rows = read_progress(yaw / "progress.csv")
  end = yaw_rows[-1].iteration
  adopt_run(_args(yaw, committed, walk={"yaw_rate_tracking": True}))
  _, second = read_reports(stage / "chunks.json")
  assert (second.first_iteration, second.last_iteration) == (FORK + 1, end)
  assert second.resumed_from == f"model_{FORK}.pt" and second.recipe.init_std is None
  assert second.recipe.walk.yaw_rate_tracking and second.adopted_from == yaw.as_posix()
  assert second.chunk_env_steps == yaw_rows[-1].env_steps - yaw_rows[FORK].env_steps
  assert [p.name for p in stage.glob("model_*.pt")] == [f"model_{end}.pt"]
  card = (stage / "MODEL_CARD.md").read_text()
  assert f"| {FORK + 1}-{end} |" in card and f"adopted from `{yaw.as_posix()}`" in card

  # The weight-5 arm after the fork is another run: its rows past 3150 are not the committed.
  before = (stage / "chunks.json").read_text()
  with pytest.raises(FastStairInputError, match=f"does not continue .*model_{end}.pt"):
    adopt_run(_args(ARMS / "fork_phase5" / "pretrain", committed))
  assert (stage / "chunks.json").read_text() == before


def test_bad_adoptions_are_named_before_anything_is_written(weight5_at_fork, tmp_path):
  committed = tmp_path / "checkpoints"
  with pytest.raises(FastStairInputError, match="--update-precision auto: give the precision"):
    adopt_run(_args(weight5_at_fork, committed, update_precision="auto"))
  with pytest.raises(FastStairInputError, match="--to-iteration 7: no .*model_7.pt"):
    adopt_run(_args(weight5_at_fork, committed, to_iteration=7))
  with pytest.raises(FastStairInputError, match="no contract.json"):
    adopt_run(_args(tmp_path, committed))
  shutil.rmtree(weight5_at_fork / "params")
  with pytest.raises(FastStairInputError, match=r"has no params/env.yaml"):
    adopt_run(_args(weight5_at_fork, committed))
  assert not committed.exists()


def _launch(first: int, args: ChunkAdoptArgs, *, fresh: bool) -> Launch:
  recipe = ChunkRecipe.of(args, fresh_actor=fresh, precision="bf16")
  return Launch(first_iteration=first, num_envs=512, recipe=recipe)


def test_a_run_that_recorded_its_launches_is_adopted_with_their_recipe(weight5_at_fork, tmp_path):
  """`train` records each launch's options (params/launches.json): options given otherwise are
  refused, each named with the run's value, and ``--update-precision auto`` takes the run's."""
  committed = tmp_path / "checkpoints"
  trained = _args(weight5_at_fork, committed)
  RunLaunches.append(weight5_at_fork, _launch(0, trained, fresh=True))
  RunLaunches.append(weight5_at_fork, _launch(2000, trained, fresh=False))  # a resume
  with pytest.raises(
    FastStairInputError, match=r"--walk\.feet-phase-weight 0 \(5\).*give the run's options"
  ):
    adopt_run(_args(weight5_at_fork, committed, walk={"feet_phase_weight": 0.0}))
  assert not committed.exists()
  adopt_run(_args(weight5_at_fork, committed, update_precision="auto"))
  (report,) = read_reports(committed / "pretrain" / "chunks.json")
  assert report.recipe == _launch(0, trained, fresh=True).recipe and report.num_envs == 512
  assert report.recipe.update_precision == "bf16" and report.recipe.init_std == 1.0


def test_iterations_two_launches_trained_otherwise_are_refused(weight5_at_fork, tmp_path):
  committed = tmp_path / "checkpoints"
  trained = _args(weight5_at_fork, committed)
  RunLaunches.append(weight5_at_fork, _launch(0, trained, fresh=True))
  later = _launch(3000, replace(trained, disturbance_scale=0.5), fresh=False)
  RunLaunches.append(weight5_at_fork, later)
  with pytest.raises(
    FastStairInputError, match=r"launch at iteration 3000 changed it.*--to-iteration 2999 first"
  ):
    adopt_run(_args(weight5_at_fork, committed))
  assert not committed.exists()


def test_iterations_before_the_launch_record_are_adopted_with_the_options_given(
  weight5_at_fork, tmp_path
):
  """A run started before `train` recorded its launches, then resumed by one that does: its
  iterations before the record take the options given, as any such run's do."""
  committed = tmp_path / "checkpoints"
  trained = _args(weight5_at_fork, committed)
  RunLaunches.append(weight5_at_fork, _launch(FORK + 1, trained, fresh=False))
  with pytest.raises(FastStairInputError, match=r"--update-precision auto: .*up to iteration"):
    adopt_run(_args(weight5_at_fork, committed, update_precision="auto"))
  adopt_run(_args(weight5_at_fork, committed, walk={"feet_phase_weight": 1.0}))
  (report,) = read_reports(committed / "pretrain" / "chunks.json")
  assert report.recipe.walk.feet_phase_weight == 1.0 and report.recipe.init_std == 1.0
