"""Checkpoints that must not be trusted: code-carrying pickles, damaged files, foreign contracts,
two trainers on one directory, temporaries of interrupted saves."""

import os
import shutil
import signal
import subprocess
import sys

import pytest
import torch

from faststair.cli import main
from faststair.rl.checkpoints import load_checkpoint, resumable_checkpoint
from faststair.rl.contract import PolicyContract
from faststair.rl.runner import FastStairRunner
from faststair.rl.train import TrainExpertLowArgs, TrainPretrainArgs, _remove_orphans
from faststair.utils.lock import RunDirLocked, run_dir_lock


class _RunsCode:
  """Unpickling this calls os.system: what a crafted checkpoint would do."""

  def __init__(self, marker):
    self.marker = marker

  def __reduce__(self):
    return (os.system, (f"touch {self.marker}",))


@pytest.fixture
def crafted(tmp_path, zero_policy):
  """A model_0.pt beside a valid contract.json whose loading would create `marker`."""
  stage = tmp_path / "pretrain"
  stage.mkdir()
  shutil.copy(zero_policy[0].parent / "contract.json", stage)
  marker = tmp_path / "ran"
  torch.save({"actor_state_dict": {}, "payload": _RunsCode(marker)}, stage / "model_0.pt")
  return stage / "model_0.pt", marker


def test_a_code_carrying_checkpoint_is_refused_everywhere(crafted, tmp_path):
  ckpt, marker = crafted
  with pytest.raises(ValueError, match="names code to run .*GLOBAL posix.system.*refused"):
    load_checkpoint(ckpt)
  # The runner's own load (resume, init, plot, mjlab's play) reads it the same way.
  runner = FastStairRunner.__new__(FastStairRunner)
  runner.device = "cpu"
  with pytest.raises(ValueError, match="refused without running it"):
    runner.load(str(ckpt))
  with pytest.raises(SystemExit, match=f"{ckpt}.* refused without running it"):
    main(["export", str(ckpt), "--out", str(tmp_path / "x.onnx")])
  with pytest.raises(ValueError, match="refused without running it"):
    TrainExpertLowArgs(init=ckpt, device="cpu", run_dir=tmp_path / "run").run()
  with pytest.raises(SystemExit, match="refused without running it"):
    main(["eval", "success", "--policy", str(ckpt), "--out", str(tmp_path / "eval")])
  # A resume treats it as unreadable: named, and nothing older to fall back to.
  with pytest.raises(ValueError, match="cannot resume .*refused without running it"):
    resumable_checkpoint(ckpt.parent)
  assert not marker.exists() and not (tmp_path / "x.onnx").exists()


def test_damaged_inputs_are_named(zero_policy, tmp_path):
  stage = tmp_path / "pretrain"
  stage.mkdir()
  shutil.copy(zero_policy[0].parent / "contract.json", stage)
  data = zero_policy[0].read_bytes()
  (stage / "model_0.pt").write_bytes(data[: len(data) // 2])
  with pytest.raises(ValueError, match="model_0.pt is damaged or truncated"):
    TrainExpertLowArgs(init=stage / "model_0.pt", device="cpu", run_dir=tmp_path / "run").run()
  (stage / "model_0.pt").write_text("a text file, not a checkpoint\n")
  with pytest.raises(ValueError, match="model_0.pt is damaged or truncated"):
    load_checkpoint(stage / "model_0.pt")
  (stage / "contract.json").write_text("{not json")
  with pytest.raises(ValueError, match="contract.json is not valid JSON"):
    PolicyContract.of_checkpoint(stage / "model_0.pt")
  (stage / "contract.json").write_text("[]")
  with pytest.raises(ValueError, match="contract.json holds a JSON list, not a policy contract"):
    PolicyContract.of_checkpoint(stage / "model_0.pt")
  (stage / "contract.json").write_text('{"format": "faststair-checkpoint/1", "stage": "pretrain"}')
  with pytest.raises(ValueError, match=r"contract.json: a faststair-checkpoint/1 contract that"):
    PolicyContract.of_checkpoint(stage / "model_0.pt")
  (stage / "contract.json").write_text('{"format": "faststair-policy/2", "stage": "pretrain"}')
  with pytest.raises(ValueError, match=r"contract.json: the field 'actor' is missing"):
    PolicyContract.of_checkpoint(stage / "model_0.pt")
  (stage / "contract.json").write_text('{"format": "faststair-policy/9"}')
  with pytest.raises(ValueError, match=r"unknown checkpoint format 'faststair-policy/9'"):
    PolicyContract.of_checkpoint(stage / "model_0.pt")
  # The train path reads the init's contract the same way (not a raw json.loads).
  with pytest.raises(ValueError, match="unknown checkpoint format"):
    TrainExpertLowArgs(init=stage / "model_0.pt", device="cpu", run_dir=tmp_path / "run").run()
  assert not (tmp_path / "run").exists()


def test_resume_skips_one_damaged_checkpoint_and_says_so(zero_policy, tmp_path, capsys):
  stage = tmp_path / "pretrain"
  stage.mkdir()
  for it in (0, 5, 9):
    shutil.copy(zero_policy[0], stage / f"model_{it}.pt")
  data = zero_policy[0].read_bytes()
  (stage / "model_9.pt").write_bytes(data[:1000])
  found = resumable_checkpoint(stage)
  assert (found.path, found.iteration) == (stage / "model_5.pt", 5)
  assert found.form == "compact"  # an actor-only file: no optimiser
  assert found.state is not None  # read once, handed on to the resume
  assert "model_9.pt is damaged or truncated" in capsys.readouterr().out
  # Set aside, so it cannot become the stage's final checkpoint again.
  names = sorted(p.name for p in stage.iterdir())
  assert names == ["model_0.pt", "model_5.pt", "model_9.pt.damaged"]
  (stage / "model_5.pt").write_bytes(b"")
  shutil.copy(stage / "model_5.pt", stage / "model_7.pt")
  with pytest.raises(ValueError, match="cannot resume .*model_7.pt.*model_5.pt"):
    resumable_checkpoint(stage)
  assert (stage / "model_7.pt").exists()  # nothing moved when nothing could be resumed


def test_one_trainer_per_run_directory(tmp_path):
  stage = tmp_path / "run" / "pretrain"
  holder = subprocess.Popen(
    [
      sys.executable,
      "-c",
      "import sys, time; from faststair.utils.lock import run_dir_lock\n"
      f"with run_dir_lock({str(stage)!r}):\n  print('held', flush=True); time.sleep(120)",
    ],
    stdout=subprocess.PIPE,
    text=True,
  )
  try:
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(RunDirLocked, match=f"being trained into by pid {holder.pid} on"):
      TrainPretrainArgs(device="cpu", run_dir=tmp_path / "run", iterations=1).run()
    # The CLI names it too, with no traceback.
    with pytest.raises(SystemExit, match=f"pid {holder.pid}"):
      main(["train", "pretrain", "--device", "cpu", "--run-dir", str(tmp_path / "run")])
  finally:
    holder.send_signal(signal.SIGKILL)
    holder.wait()
  # A dead holder's lock is taken over (the kernel dropped its flock).
  with run_dir_lock(stage) as lock:
    assert f"pid {os.getpid()}" in lock.read_text()


def test_orphans_of_interrupted_saves_are_removed_on_the_next_start(tmp_path, capsys):
  stage = tmp_path / "pretrain"
  stage.mkdir()
  (stage / ".model_7.pt.x1y2.tmp").write_bytes(b"\0" * 1000)
  (stage / "model_6.pt").write_bytes(b"kept")
  _remove_orphans(stage)
  assert sorted(p.name for p in stage.iterdir()) == ["model_6.pt"]
  assert "removing .model_7.pt.x1y2.tmp" in capsys.readouterr().out


def test_run_dir_that_is_a_file_is_named_before_any_work(tmp_path):
  (tmp_path / "afile").write_text("x")
  with pytest.raises(NotADirectoryError, match="afile is a file"):
    TrainPretrainArgs(device="cpu", run_dir=tmp_path / "afile", iterations=1).run()
