"""The committed (compact) checkpoint form: a third of the size, and a resume from it continues
training without the jump a lost optimiser state would cause."""

import shutil

import pytest
import torch
from rsl_rl.algorithms import PPO

from faststair.rl import runner as runner_module
from faststair.rl.checkpoints import compact_state, is_compact, write_compact
from faststair.rl.train import TrainPretrainArgs

ARGS = dict(num_envs=8, device="cpu", save_interval=100)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
  """A stage-1 run of 4 iterations: the adaptive schedule has moved the learning rate."""
  run = tmp_path_factory.mktemp("base")
  TrainPretrainArgs(iterations=4, run_dir=run, **ARGS).run()
  return run / "pretrain"


@pytest.fixture
def actor_steps(monkeypatch):
  """The norm of each PPO update's change of the actor's parameters, in order."""
  steps = []
  update = PPO.update

  def recording(self):
    before = torch.cat([p.detach().flatten().clone() for p in self.actor.parameters()])
    out = update(self)
    after = torch.cat([p.detach().flatten() for p in self.actor.parameters()])
    steps.append(float((after - before).norm()))
    return out

  monkeypatch.setattr(PPO, "update", recording)
  return steps


def _resume(trained, dst, compact: bool) -> None:
  stage = dst / "pretrain"
  stage.mkdir(parents=True)
  shutil.copy(trained / "contract.json", stage)
  if compact:
    write_compact(trained / "model_3.pt", stage / "model_3.pt")
  else:
    shutil.copy(trained / "model_3.pt", stage)
  TrainPretrainArgs(iterations=6, run_dir=dst, resume=True, **ARGS).run()


def test_compact_form_keeps_weights_rate_and_counters(trained, tmp_path):
  full = torch.load(trained / "model_3.pt", weights_only=False)
  compact = compact_state(full)
  assert is_compact(compact) and not is_compact(full)
  for key in ("actor_state_dict", "critic_state_dict"):
    assert compact[key].keys() == full[key].keys()
  ours = compact["infos"]["faststair"]
  lr = full["optimizer_state_dict"]["param_groups"][0]["lr"]
  assert ours["learning_rate"] == lr != 1e-3  # adapted away from the configured rate
  assert ours["env_steps"] == 4 * 24 * 8 and ours["form"] == "compact"
  assert ours["terrain_levels"].shape == (8,)
  out = write_compact(trained / "model_3.pt", tmp_path / "model_3.pt")
  assert out.stat().st_size < 0.4 * (trained / "model_3.pt").stat().st_size


def test_resume_from_compact_has_no_spike(trained, tmp_path, actor_steps, capsys):
  _resume(trained, tmp_path / "full", compact=False)
  exact = list(actor_steps)
  actor_steps.clear()
  _resume(trained, tmp_path / "compact", compact=True)
  assert "is compact (no optimiser moments)" in capsys.readouterr().out
  resumed = list(actor_steps)
  actor_steps.clear()
  assert len(exact) == len(resumed) == 2 and min(exact) > 0
  # The first update only re-estimates Adam's moments; the next moves like an exact resume.
  assert resumed[0] == 0.0
  assert 0 < resumed[1] < 2 * max(exact)
  # The detector sees the spike of rsl_rl's plain optimiser-less load (learning rate back
  # at its configured 1e-3, fresh moments).
  with pytest.MonkeyPatch.context() as mp:
    mp.setattr(runner_module.FastStairRunner, "_reestimate_moments", lambda *a: None)
    _resume(trained, tmp_path / "naive", compact=True)
  assert actor_steps[0] > 5 * max(exact)
  # The counters carried on: 6 iterations of 24 x 8 env steps.
  final = torch.load(tmp_path / "compact" / "pretrain" / "model_5.pt", weights_only=False)
  assert final["infos"]["faststair"]["env_steps"] == 6 * 24 * 8
