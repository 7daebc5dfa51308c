"""--gpu-ids as mjlab's train takes it: which processes, which GPUs, and torchrunx's launch."""

import os

import pytest

from faststair.rl.launch import LaunchPlan, launch_plan, launch_workers, worker_rank
from faststair.rl.train import TrainPretrainArgs
from faststair.tasks.stages import PRETRAIN


def test_plans(monkeypatch):
  monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "2,3,5,7")
  assert launch_plan("auto", "cpu") == LaunchPlan(
    workers=1, cuda_visible_devices=None, device="cpu"
  )
  assert launch_plan(None, "auto") == LaunchPlan(workers=1, cuda_visible_devices=None, device="cpu")
  # Indices into CUDA_VISIBLE_DEVICES, as mjlab's select_gpus reads them; one GPU is torch's
  # device of that index (physical GPU 5 here), the environment left as it is.
  assert launch_plan([2], "auto") == LaunchPlan(
    workers=1, cuda_visible_devices=None, device="cuda:2"
  )
  two = launch_plan([1, 3], "auto")
  assert (two.workers, two.cuda_visible_devices) == (2, "3,7")
  assert launch_plan("all", "auto").workers == 4
  with pytest.raises(ValueError, match=r"\[4\] out of range; 4 GPUs are visible"):
    launch_plan([0, 4], "auto")
  with pytest.raises(ValueError, match="names a GPU twice"):
    launch_plan([1, 1], "auto")
  with pytest.raises(ValueError, match="--device cuda:1 and --gpu-ids \\[0\\] both"):
    launch_plan([0], "cuda:1")
  monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "")
  with pytest.raises(ValueError, match="no GPU is visible"):
    launch_plan("all", "auto")


def test_several_gpus_launch_one_torchrunx_worker_each(monkeypatch, tmp_path):
  """The launch on a CPU: a stand-in for torchrunx.Launcher records what it was asked."""
  seen = {}

  class Launcher:
    def __init__(self, **kw):
      seen["launcher"] = kw

    def run(self, fn, *args):
      seen["fn"], seen["args"] = fn, args

      class Result:
        def rank(self, i):
          return f"rank {i}"

      return Result()

  monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "0,1,2")
  monkeypatch.setattr("torchrunx.Launcher", Launcher)
  args = TrainPretrainArgs(gpu_ids=[0, 2], iterations=1, run_dir=tmp_path)
  assert args.run() == "rank 0"
  kw = seen["launcher"]
  assert kw["hostnames"] == ["localhost"] and kw["workers_per_host"] == 2
  assert kw["backend"] is None  # rsl_rl initialises NCCL itself
  assert "MUJOCO*" in kw["copy_env_vars"] and "CUDA*" in kw["copy_env_vars"]
  assert os.environ["CUDA_VISIBLE_DEVICES"] == "0,2"
  assert seen["fn"].__name__ == "_train_worker" and seen["args"][0] == PRETRAIN
  # The launcher trained and wrote nothing; it holds the stage's lock for the workers.
  assert [p.name for p in tmp_path.iterdir()] == ["pretrain"]
  assert [p.name for p in (tmp_path / "pretrain").iterdir()] == [".lock"]


def test_worker_rank(monkeypatch):
  assert worker_rank() == (0, 0, 1)
  monkeypatch.setenv("RANK", "3")
  monkeypatch.setenv("LOCAL_RANK", "1")
  monkeypatch.setenv("WORLD_SIZE", "4")
  assert worker_rank() == (3, 1, 4)


def test_launch_workers_sets_the_visible_gpus(monkeypatch):
  calls = []

  class Launcher:
    def __init__(self, **kw):
      calls.append(kw["workers_per_host"])

    def run(self, fn, *args):
      return type("R", (), {"rank": lambda self, i: fn(*args)})()

  monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "0,1,2,3")
  plan = LaunchPlan(workers=3, cuda_visible_devices="1,2,3", device="cuda")
  assert launch_workers(plan, lambda x: x * 2, 21, launcher_cls=Launcher) == 42
  assert calls == [3]
  assert os.environ["CUDA_VISIBLE_DEVICES"] == "1,2,3"
