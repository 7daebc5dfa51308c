"""mjlab's own registry lists FastStair's tasks (through the mjlab.tasks entry point)."""

import subprocess
import sys

from faststair.rl.register import task_id


def test_task_ids():
  assert task_id("pretrain", "g1") == "FastStair-Pretrain-G1"
  assert task_id("expert-low", "g1", play=True) == "FastStair-ExpertLow-G1-Play"
  assert task_id("stage1-only", "oli") == "FastStair-Stage1Only-OLI"


def test_mjlab_lists_the_tasks_when_imported_first():
  code = (
    "import mjlab.tasks\n"
    "from mjlab.tasks.registry import list_tasks, load_env_cfg\n"
    "ids = [t for t in list_tasks() if t.startswith('FastStair-')]\n"
    "print(' '.join(ids))\n"
    "play = load_env_cfg('FastStair-Pretrain-G1-Play')\n"
    "print('push_robot' in play.events, play.observations['actor'].enable_corruption)\n"
  )
  res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
  ids, flags = res.stdout.strip().splitlines()[-2:]
  for stage in ("Pretrain", "ExpertLow", "ExpertHigh", "Lora"):
    assert f"FastStair-{stage}-G1" in ids.split() and f"FastStair-{stage}-G1-Play" in ids.split()
  assert flags == "False False"  # play: no pushes, no observation noise
