"""The GPU chunk flow, dry-run on the CPU: scripts/gpu/train_chunk.sh trains from the committed
run and writes its return to a fake $OUT; `faststair chunk commit` installs it; the next chunk
resumes from what was committed."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from faststair.rl.chunk import ChunkReport, ChunkRunArgs, commit_chunk
from faststair.rl.contract import PolicyContract
from faststair.rl.params import read_params
from faststair.rl.ppo_settings import PpoSettings
from faststair.rl.precision import resolve_update_precision
from faststair.rl.progress import read_progress
from faststair.rl.recipe import LEGACY_PPO, ChunkRecipe
from faststair.rl.train import TrainPretrainArgs
from faststair.tasks.stairs_env_cfg import GAIT_CONTACT_TERM
from faststair.tasks.walk_levers import WalkLevers

REPO = Path(__file__).resolve().parents[2]
RETURN_LIMIT = 16 * 2**20  # a device call returns at most 8 files of 16 MiB each


def _chunk(tmp_path, out: str, iterations: int, bench_steps: int, options=()) -> str:
  env = {
    **os.environ,
    "OUT": str(tmp_path / out),
    "CHECKPOINTS": str(tmp_path / "checkpoints" / "g1"),
    "NUM_ENVS": "4",
    "DEVICE": "cpu",
    "BENCH_STEPS": str(bench_steps),
    "ITERATIONS": str(iterations),
    "WORK_DIR": str(tmp_path / "work"),
    "SITE": str(tmp_path / "no-site"),
    "PYTHON": sys.executable,
  }
  done = subprocess.run(
    # 20 minutes: an upper bound (ITERATIONS ends the chunk), with room for a loaded machine,
    # where the benchmark alone can take minutes.
    ["bash", str(REPO / "scripts" / "gpu" / "train_chunk.sh"), "pretrain", "20", *options],
    env=env,
    capture_output=True,
    text=True,
    timeout=1200,
  )
  assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
  return done.stdout


@pytest.fixture(scope="module")
def flow(tmp_path_factory):
  tmp = tmp_path_factory.mktemp("chunks")
  (tmp / "checkpoints" / "g1").mkdir(parents=True)
  log1 = _chunk(tmp, "out1", iterations=2, bench_steps=2)
  first = {p.name: p.stat().st_size for p in (tmp / "out1").iterdir()}
  # The policy contract under its legacy name, twice: the return of a job started before the
  # rename, and then the committed stage as checkpoints/ holds it (the second chunk seeds from it).
  (tmp / "out1" / "contract.json").rename(tmp / "out1" / "kind.json")
  stage = tmp / "checkpoints" / "g1" / "pretrain"
  commit_chunk(tmp / "out1", tmp / "checkpoints" / "g1")
  assert not (stage / "kind.json").exists()
  card1 = (stage / "MODEL_CARD.md").read_text()
  (stage / "contract.json").rename(stage / "kind.json")
  # The script passes what follows MINUTES to `chunk run`: the second chunk at half the pushes,
  # with the gait-contact reward and two PPO settings changed, its update's precision auto.
  log2 = _chunk(tmp, "out2", iterations=4, bench_steps=0, options=[
      "--disturbance-scale", "0.5", "--gait-contact-weight", "0.5",
      "--ppo.mini-batches", "2", "--ppo.learning-rate", "2e-4", "--update-precision", "auto",
    ],
  )  # fmt: skip
  commit_chunk(tmp / "out2", tmp / "checkpoints" / "g1")
  return tmp, first, card1, log1, log2


def test_a_chunk_returns_what_the_runbook_promises(flow):
  tmp, first, _, log1, _ = flow
  expected = {"model_1.pt", "contract.json", "progress.csv", "chunk.json", "bench_env.json"}
  assert set(first) == expected | {"train.log"}
  assert len(first) <= 8 and max(first.values()) < RETURN_LIMIT
  assert first["model_1.pt"] < 10_000_000  # small enough to commit
  report = ChunkReport.read(tmp / "out1" / "chunk.json")
  assert (report.first_iteration, report.last_iteration) == (0, 1)
  assert report.env_steps == report.chunk_env_steps == 2 * 24 * 4
  assert report.throughput_vs_mjlab > 0 and report.planner_ms_per_step > 0
  assert report.resumed_from is None and report.device == "cpu"
  # The options it trained with: none given, so the defaults (the walk levers the recipe's);
  # it built its actor (std 1.0).
  assert report.recipe == ChunkRecipe(
    init_std=1.0, output_init_gain=1.0, update_precision="fp32", disturbance_scale=1.0,
    walk=WalkLevers(),
  )  # fmt: skip
  rows = read_progress(tmp / "out1" / "progress.csv")
  assert [r.iteration for r in rows] == [0, 1] and rows[-1].env_steps == 192
  assert "[faststair chunk] pretrain: iterations 0..1" in log1
  # Each checkpoint refreshed the return (a command killed later still brings one back); the
  # final one replaced it.
  assert "return updated: model_0.pt" in log1 and "return updated: model_1.pt" in log1


def test_the_next_chunk_resumes_from_the_committed_one(flow, figure):
  tmp, _, card1, _, log2 = flow
  assert "iterations: 2 (checkpoint `model_1.pt`)" in card1
  assert "resuming pretrain from" in log2 and "is compact (no optimiser moments)" in log2
  report = ChunkReport.read(tmp / "out2" / "chunk.json")
  assert (report.first_iteration, report.last_iteration) == (2, 3)
  assert report.resumed_from == "model_1.pt" and report.env_steps == 4 * 24 * 4
  # A resumed chunk keeps the checkpoint's actor (its init options did nothing), and trained
  # with the scale it was given: the resolved env config it dumped has the halved kicks. auto
  # is recorded as the precision it took on this CPU, in the report and the agent config.
  took = resolve_update_precision("auto", "cpu")
  assert f"--update-precision auto: {took} on cpu" in log2
  assert report.recipe == ChunkRecipe(
    init_std=None, output_init_gain=None, update_precision=took, disturbance_scale=0.5,
    gait_contact_weight=0.5, ppo=PpoSettings(mini_batches=2, learning_rate=2e-4),
    walk=WalkLevers(),
  )  # fmt: skip
  stage = tmp / "work" / "run" / "pretrain"
  env_yaml = read_params(stage, "env")
  assert env_yaml["rewards"][GAIT_CONTACT_TERM]["weight"] == 0.5
  agent = read_params(stage, "agent")["algorithm"]
  assert (agent["num_mini_batches"], agent["learning_rate"]) == (2, 2e-4)
  assert agent["update_precision"] == took
  # The rate asked for replaced the one the checkpoint recorded; the first resumed update
  # (moments only) leaves it as it is.
  (first,) = (r for r in read_progress(tmp / "out2" / "progress.csv") if r.iteration == 2)
  assert first.learning_rate == pytest.approx(2e-4)
  kicks = env_yaml["events"]["push_robot"]["params"]["velocity_range"]
  assert list(kicks["x"]) == [-0.25, 0.25]
  assert list(env_yaml["events"]["force_impulse"]["params"]["force_range"]) == [-30.0, 30.0]
  stage = tmp / "checkpoints" / "g1" / "pretrain"
  # One checkpoint per stage in the tree: the committed one was replaced.
  assert sorted(p.name for p in stage.glob("model_*.pt")) == ["model_3.pt"]
  assert "optimizer_state_dict" not in torch.load(stage / "model_3.pt", weights_only=False)
  assert [r.iteration for r in read_progress(stage / "progress.csv")] == [0, 1, 2, 3]
  chunks = json.loads((stage / "chunks.json").read_text())["chunks"]
  assert [c["last_iteration"] for c in chunks] == [1, 3]
  card = (stage / "MODEL_CARD.md").read_text()
  assert "iterations: 4 (checkpoint `model_3.pt`), env steps: 384" in card
  assert "engine of the latest chunk: `mujoco` (MuJoCo C in threads" in card  # a CPU chunk
  assert "| 0-1 |" in card and "| 2-3 |" in card
  assert (
    "new actor: init std 1, output gain 1; update fp32; disturbances x1; walk levers recipe |"
  ) in card
  assert (
    f"actor from the checkpoint; update {took}; disturbances x0.5; gait contact 0.5; "
    "PPO mini_batches=2, learning_rate=0.0002; walk levers recipe |"
  ) in card
  # Four panels (16 x 3 in at 80 dpi), each with its curve drawn.
  px = figure(stage / "curve.png", size=(1280, 240), colours=("C0",))
  assert px.share("C0") > 4 * 100 / (1280 * 240)  # at least ~100 px of line per panel
  # contract.json names its inits relative to the committed run, not the device's /tmp; the
  # legacy kind.json the stage held before is gone (one contract, under its one name).
  assert PolicyContract.read(stage / "contract.json").init_from == {}
  assert not (stage / "kind.json").exists()


def test_stale_or_wrong_returns_are_refused(flow):
  tmp, *_ = flow
  with pytest.raises(ValueError, match="trained from iteration 0, but .*model_3.pt ends at 3"):
    commit_chunk(tmp / "out1", tmp / "checkpoints" / "g1")
  with pytest.raises(FileNotFoundError, match="no chunk.json"):
    commit_chunk(tmp / "work", tmp / "checkpoints" / "g1")
  (tmp / "empty").mkdir()
  wrong_order = ChunkRunArgs(
    stage="expert-low", minutes=1, checkpoints=tmp / "empty", out=tmp / "x", work_dir=tmp / "w"
  )
  with pytest.raises(ValueError, match="holds no checkpoint: train pretrain first"):
    wrong_order.run()
  other_envs = ChunkRunArgs(
    stage="pretrain", minutes=1, checkpoints=tmp / "checkpoints" / "g1", out=tmp / "x",
    work_dir=tmp / "w3", num_envs=8, device="cpu", bench=tmp / "out1" / "bench_env.json",
  )  # fmt: skip
  with pytest.raises(ValueError, match="timed g1 at 4 envs, this chunk trains g1 at 8"):
    other_envs.run()
  with pytest.raises(ValueError, match="lora stage cannot be trained in chunks yet"):
    ChunkRunArgs(stage="lora", minutes=1, checkpoints=tmp / "empty", out=tmp / "x").run()


def test_training_continues_from_the_committed_run(flow, capsys):
  """What `faststair pipeline --run-dir checkpoints/g1` does for each stage: resume."""
  tmp, *_ = flow
  run = tmp / "copy"
  shutil.copytree(tmp / "checkpoints" / "g1", run)
  TrainPretrainArgs(num_envs=4, iterations=5, device="cpu", run_dir=run, resume=True).run()
  out = capsys.readouterr().out
  assert "resuming pretrain from" in out and "[faststair] pretrain it 5/5 [##########]" in out
  assert [r.iteration for r in read_progress(run / "pretrain" / "progress.csv")] == list(range(5))


def test_a_re_rendered_card_lists_the_stages_evaluations(flow):
  """``faststair chunk card`` re-renders a committed stage's card: after an eval written
  into ``evals/<name>/`` and its report, the card names them (before: how to make them)."""
  from faststair.cli import main

  tmp, *_ = flow
  checkpoints = tmp / "checkpoints" / "g1"
  stage = checkpoints / "pretrain"
  assert (
    "Not evaluated yet: `faststair eval ... --out pretrain/evals/<name>`"
    in (stage / "MODEL_CARD.md").read_text()
  )
  (stage / "evals" / "m1_flat").mkdir(parents=True)
  (stage / "evals" / "m1_flat" / "results.json").write_text("{}\n")
  (stage / "EVALUATION.md").write_text("# report\n")
  main(["chunk", "card", "pretrain", "--checkpoints", str(checkpoints)])
  card = (stage / "MODEL_CARD.md").read_text()
  assert "`evals/<name>/results.json`, each with its command line: `m1_flat`." in card
  assert "[EVALUATION.md](EVALUATION.md)" in card and "Not evaluated yet" not in card
  assert "iterations: 4 (checkpoint `model_3.pt`)" in card  # the rest as committed
  with pytest.raises(SystemExit, match="not a committed stage: no chunks.json"):
    main(["chunk", "card", "expert-low", "--checkpoints", str(checkpoints)])


def test_a_chunk_list_with_a_missing_or_malformed_field_is_named(tmp_path):
  from faststair.rl.chunk import read_reports

  committed = Path(__file__).parents[2] / "checkpoints" / "g1" / "pretrain" / "chunks.json"
  good = json.loads(committed.read_text())
  assert [r.to_json() for r in read_reports(committed)] == good["chunks"]  # round trip
  path = tmp_path / "chunks.json"
  del good["chunks"][0]["wall_s"]
  path.write_text(json.dumps(good))
  with pytest.raises(ValueError, match=r"chunks.json: the field 'chunks.0.wall_s' is missing"):
    read_reports(path)
  good["chunks"][0]["wall_s"] = "long"
  path.write_text(json.dumps(good))
  with pytest.raises(ValueError, match=r"chunks.json: chunks.0.wall_s must be a number"):
    read_reports(path)


def test_a_report_from_before_the_options_were_recorded_reads_without_them(tmp_path):
  from faststair.rl.chunk import read_reports

  committed = Path(__file__).parents[2] / "checkpoints" / "g1" / "pretrain" / "chunks.json"
  legacy = json.loads(committed.read_text())["chunks"][0]
  legacy.pop("recipe", None)
  assert ChunkReport.from_json(legacy).recipe is None
  assert "recipe" not in ChunkReport.from_json(legacy).to_json()  # written back as it was
  recipe = {"init_std": 0.3, "output_init_gain": 0.01, "update_precision": "bf16"}
  path = tmp_path / "chunks.json"
  path.write_text(json.dumps({"chunks": [{**legacy, "recipe": recipe}]}))
  with pytest.raises(ValueError, match=r"the field 'chunks.0.recipe.disturbance_scale' is missing"):
    read_reports(path)
  path.write_text(
    json.dumps({"chunks": [{**legacy, "recipe": {**recipe, "disturbance_scale": 0.5}}]})
  )
  (report,) = read_reports(path)
  # It names no walk levers and no PPO settings: written before they existed, when every lever
  # was off and the learning-rate floor rsl_rl's 1e-5.
  assert report.recipe.walk == WalkLevers.off() and report.recipe.ppo == LEGACY_PPO
  assert report.recipe.summary() == (
    "new actor: init std 0.3, output gain 0.01; update bf16; disturbances x0.5; "
    "PPO learning_rate_min=1e-05; walk levers "
    "the recipe but feet_phase_weight=0, penalty_curriculum=None, rough_with_level=False, "
    "phase_travel_std=None, yaw_rate_tracking=False"
  )
  assert {"walk", "ppo"}.isdisjoint(report.recipe.to_json())  # and writes back as it was
  assert ChunkReport.from_json(report.to_json()) == report
  for bad, message in (
    ({"update_precision": "fp16"}, r"chunks.0.recipe.update_precision must be one of"),
    ({"disturbance_scale": 1.5}, r"chunks.0.recipe.disturbance_scale must be in \[0, 1\]"),
    ({"init_std": 0.0}, r"chunks.0.recipe.init_std must be in \(0, 10\]"),
  ):
    entry = {**legacy, "recipe": {**recipe, "disturbance_scale": 0.5, **bad}}
    path.write_text(json.dumps({"chunks": [entry]}))
    with pytest.raises(ValueError, match=message):
      read_reports(path)
