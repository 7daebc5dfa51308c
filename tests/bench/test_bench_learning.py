"""`faststair bench learning` end to end on a tiny budget: both arms run from the same policy,
the control stays frozen, and the curves and the separation land in the output."""

import json

import pytest

from faststair.bench.learning import BenchLearningArgs, bench_learning, separation
from faststair.tasks.names import PENALTY_CURRICULUM_TERM
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.walk_levers import WalkLevers


def test_learned_arm_updates_and_control_stays_frozen(tmp_path, figure):
  out = tmp_path / "bl"
  args = BenchLearningArgs(num_envs=2, iterations=2, seeds=(0,), device="cpu", out=out)
  result = bench_learning(args)
  saved = json.loads((out / "learning.json").read_text())
  # 15 x 8 in at 80 dpi, the learned arm's curves in blue (the control's grey is not told apart
  # from antialiased black text by colour).
  figure(out / "learning.png", size=(1200, 640), colours=("tab:blue",), min_share=1e-3)
  run = saved["runs"]["0"]
  assert [len(run[a]) for a in ("learned", "control")] == [2, 2]
  # Same seed, same initial policy (the learned arm then diverges from it).
  init = result["actor_init_norm"]["0"]
  assert init["learned"] == init["control"] > 0.0
  change = result["actor_change"]["0"]
  assert change["control"] == 0.0 and change["learned"] > 0.0
  assert set(saved["separation"]) >= {"episode_length", "termination_rate"}


def test_separation_compares_the_gap_with_the_seed_spread():
  def arm(values):
    return [{"x": v} for v in values]

  runs = {
    "0": {"learned": arm([1, 1, 1, 9]), "control": arm([1, 1, 1, 2])},
    "1": {"learned": arm([1, 1, 1, 7]), "control": arm([1, 1, 1, 1])},
  }
  s = separation(runs, "x")
  assert s["gap"] == pytest.approx(8 - 1.5) and s["seed_spread"] == pytest.approx(2.0)
  assert s["separated"]
  runs["1"]["learned"] = arm([1, 1, 1, 1])
  assert not separation(runs, "x")["separated"]  # gap 3.5 against a spread of 8


def test_bad_budgets_and_outputs_are_refused_before_any_env_is_built(tmp_path):
  with pytest.raises(ValueError, match="--iterations"):
    bench_learning(BenchLearningArgs(iterations=0, out=tmp_path / "a"))
  (tmp_path / "file").write_text("x")
  with pytest.raises(NotADirectoryError, match="file"):
    bench_learning(BenchLearningArgs(out=tmp_path / "file"))


def _plain(x):
  """A config as plain data, callables by their qualified names."""
  if isinstance(x, dict):
    return {k: _plain(v) for k, v in x.items()}
  if isinstance(x, list | tuple):
    return [_plain(v) for v in x]
  return getattr(x, "__qualname__", x) if callable(x) else x


def test_stage1_preset_is_train_pretrain_and_wiring_changes_only_what_it_documents():
  from dataclasses import asdict

  from faststair.bench.learning import PRESET_DEFAULTS, wiring_preset
  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  robot = robot_spec("g1")
  env_cfg, agent_cfg = wiring_preset(robot, PRESET_DEFAULTS["stage1"])
  # `train pretrain`'s task: stage 1 with the walking recipe's levers.
  full = WalkLevers().apply(stairs_env_cfg(robot, PRETRAIN))
  assert _plain(asdict(env_cfg)) == _plain(asdict(full))
  assert asdict(agent_cfg) == asdict(stairs_ppo_cfg(PRETRAIN, "g1"))
  wiring, _ = wiring_preset(robot, PRESET_DEFAULTS["wiring"])
  assert PENALTY_CURRICULUM_TERM in full.curriculum
  assert PENALTY_CURRICULUM_TERM not in wiring.curriculum  # returns on one scale per arm
  # Table I's weights (and mjlab's reward set) are the stage's.
  assert {n: t.weight for n, t in wiring.rewards.items()} == {
    n: t.weight for n, t in full.rewards.items()
  }
  assert list(wiring.scene.terrain.terrain_generator.sub_terrains) == ["flat"]
  assert "push_robot" not in wiring.events and "force_impulse" not in wiring.events
