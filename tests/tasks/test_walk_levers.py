"""The walking protocol's task levers: refused out of range, and each wired as described."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from faststair.tasks.mdp.curriculums import penalty_scale
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.walk_levers import FEET_PHASE_TERM, PENALTY_CURRICULUM_TERM, WalkLevers
from faststair.utils.errors import FastStairInputError


def off(**levers) -> WalkLevers:
  """`levers` on, every other lever off (the recipe before the walking protocol)."""
  return replace(WalkLevers.off(), **levers)


@pytest.mark.parametrize(
  ("levers", "message"),
  [
    (off(feet_phase_weight=-1.0), "--walk.feet-phase-weight must be in \\[0, 10\\]"),
    (off(feet_phase_weight=11.0), "got 11.0"),
    (off(penalty_curriculum=0.0), "--walk.penalty-curriculum must be in \\(0, 1\\]"),
    (off(penalty_curriculum=1.5), "got 1.5"),
    (off(reference_init=0.0), "--walk.reference-init must be in \\(0, 1\\]"),
    (off(reference_init=0.5, motions="/nonexistent"), "--walk.motions /nonexistent is not"),
    (off(baseline_scale=0.0), "--walk.baseline-scale must be in \\(0, 2\\], got 0.0"),
    (off(baseline_scale=float("nan")), "--walk.baseline-scale must be in"),
    (
      off(feet_phase_weight=1.0, phase_travel_std=0.0),
      "--walk.phase-travel-std must be in \\(0, 2\\] m/s, got 0.0",
    ),
    (off(feet_phase_weight=1.0, phase_travel_std=2.5), "got 2.5"),
    (WalkLevers(phase_travel_std=3.0), "--walk.phase-travel-std must be in"),
    (WalkLevers(feet_phase_apex=0.02), "--walk.feet-phase-apex must be in \\[0.03, 0.25\\] m"),
    (WalkLevers(feet_phase_apex=float("nan")), "--walk.feet-phase-apex must be in"),
  ],
)
def test_bad_levers_are_refused_by_name(levers, message):
  with pytest.raises(FastStairInputError, match=message):
    levers.check_inputs()


def test_penalty_scale_by_hand():
  assert penalty_scale(0.0, 20.0, 0.1) == pytest.approx(0.1)
  assert penalty_scale(5.0, 20.0, 0.1) == pytest.approx(0.1 + 0.9 * 0.5)  # episodes ~10 s
  assert penalty_scale(10.0, 20.0, 0.1) == pytest.approx(1.0)
  assert penalty_scale(15.0, 20.0, 0.25) == pytest.approx(1.0)  # capped at the full weight


def test_penalty_curriculum_ages_count_only_this_processes_steps():
  """A resume restores `common_step_counter` (millions of steps): the random ages that
  rsl_rl's runner gives the episodes at the start must still not count as survival."""
  from types import SimpleNamespace

  from faststair.tasks.mdp.curriculums import penalty_curriculum

  term_w = SimpleNamespace(weight=-2.0)
  rm = SimpleNamespace(active_terms=["t"], get_term_cfg=lambda name: term_w)
  env = SimpleNamespace(
    reward_manager=rm,
    common_step_counter=0,
    episode_length_buf=torch.zeros(4),
    step_dt=0.02,
    max_episode_length_s=20.0,
    max_episode_length=1000,
  )
  term = penalty_curriculum(SimpleNamespace(params={"start": 0.1}), env)
  env.common_step_counter = 3_000_000  # the runner's load
  env.episode_length_buf = torch.full((4,), 900.0)  # init_at_random_ep_len
  assert float(term(env, None, start=0.1)["penalty_scale"]) == pytest.approx(0.1)
  assert term_w.weight == pytest.approx(-0.2)
  env.common_step_counter += 250  # 250 steps later: ages are at most 250 steps (5 s)
  assert float(term(env, None, start=0.1)["penalty_scale"]) == pytest.approx(0.1 + 0.9 * 0.5)
  assert term_w.weight == pytest.approx(-2.0 * 0.55)


def test_levers_off_leave_the_task_as_it_is():
  from faststair.robots import robot_spec
  from faststair.tasks import mdp
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN)
  rewards, curriculum = set(cfg.rewards), set(cfg.curriculum)
  angular = cfg.rewards["track_angular_velocity"].func
  WalkLevers.off().apply(cfg)
  assert set(cfg.rewards) == rewards and set(cfg.curriculum) == curriculum
  assert cfg.rewards["track_angular_velocity"].func is angular is not mdp.track_yaw_rate_exp
  assert not cfg.scene.terrain.terrain_generator.sub_terrains["rough"].scale_with_difficulty
  # The gate alone has no term to gate: nothing is added, and it is no error.
  off(phase_travel_std=0.5).apply(cfg)
  assert set(cfg.rewards) == rewards


def test_the_recipe_is_the_adopted_levers():
  """The defaults are what the walking protocol adopted (docs/learning.md): the feet-phase term
  at holosoma's 5 gated on travel at 0.5 m/s, the 0.1x penalty curriculum, rough bumps with
  the level and yaw-rate tracking; reference-state init and the baseline scale stay off."""
  from faststair.robots import robot_spec
  from faststair.tasks import mdp
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  recipe = WalkLevers()
  assert recipe == off(
    feet_phase_weight=5.0, phase_travel_std=0.5, penalty_curriculum=0.1, rough_with_level=True,
    yaw_rate_tracking=True,
  )  # fmt: skip
  assert recipe.summary() == "recipe"
  assert WalkLevers.off().summary() == (
    "feet_phase_weight=0, penalty_curriculum=None, rough_with_level=False, "
    "phase_travel_std=None, yaw_rate_tracking=False"
  )
  cfg = recipe.apply(stairs_env_cfg(robot_spec("g1"), PRETRAIN))
  phase = cfg.rewards[FEET_PHASE_TERM]
  assert phase.func is mdp.feet_phase_travel_exp and phase.weight == 5.0
  assert phase.params == {"travel_std": 0.5, "apex": 0.09}
  assert cfg.rewards["track_angular_velocity"].func is mdp.track_yaw_rate_exp
  assert cfg.curriculum[PENALTY_CURRICULUM_TERM].params == {"start": 0.1}
  assert cfg.scene.terrain.terrain_generator.sub_terrains["rough"].scale_with_difficulty
  # A file written before the levers existed names none of them: every lever was off.
  assert WalkLevers.from_json({}) == WalkLevers.off()


def test_the_swing_apex_reaches_the_feet_phase_term_and_reads_back():
  from faststair.robots import robot_spec
  from faststair.tasks import mdp
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  higher = replace(WalkLevers(), feet_phase_apex=0.12)
  assert higher.summary() == "feet_phase_apex=0.12"
  cfg = higher.apply(stairs_env_cfg(robot_spec("g1"), PRETRAIN))
  assert cfg.rewards[FEET_PHASE_TERM].params == {"travel_std": 0.5, "apex": 0.12}
  ungated = replace(higher, phase_travel_std=None).apply(stairs_env_cfg(robot_spec("g1"), PRETRAIN))
  term = ungated.rewards[FEET_PHASE_TERM]
  assert term.func is mdp.feet_phase_height_exp and term.params == {"apex": 0.12}
  assert WalkLevers.from_json(higher.to_json()) == higher
  # A record from before the apex was a lever trained the 9 cm bump, and writes back unchanged.
  legacy = WalkLevers().to_json()
  assert "feet_phase_apex" not in legacy and WalkLevers.from_json(legacy) == WalkLevers()
  assert higher.to_json()["feet_phase_apex"] == 0.12


def test_levers_on_wire_their_terms_and_the_curriculum_scales_only_penalties():
  from faststair.engines import make_env
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  levers = off(feet_phase_weight=2.0, penalty_curriculum=0.1, rough_with_level=True)
  cfg = levers.apply(stairs_env_cfg(robot_spec("g1"), PRETRAIN))
  assert cfg.rewards[FEET_PHASE_TERM].weight == 2.0
  assert cfg.scene.terrain.terrain_generator.sub_terrains["rough"].scale_with_difficulty
  base = {name: term.weight for name, term in cfg.rewards.items() if term is not None}
  cfg.scene.num_envs = 2
  gen = cfg.scene.terrain.terrain_generator
  gen.num_rows, gen.num_cols = 2, 4
  env = make_env(cfg, "cpu", engine="mujoco", threads=1)
  try:
    env.reset()
    rm = env.reward_manager
    for _ in range(5):
      env.step(torch.zeros(2, env.action_manager.total_action_dim))
    env.episode_length_buf[:] = int(0.25 * env.max_episode_length)  # ~5 s old: episodes ~10 s
    # As rsl_rl's random initial ages: older than the 5 steps trained, so not survival.
    env.curriculum_manager.compute(env_ids=torch.tensor([0]))
    first = penalty_scale(env.common_step_counter * env.step_dt, 20.0, 0.1)
    assert first < 0.12
    for name in rm.active_terms:
      if base[name] < 0:
        assert rm.get_term_cfg(name).weight == pytest.approx(base[name] * first), name
    env.common_step_counter = env.max_episode_length  # a long training: the ages count
    env.curriculum_manager.compute(env_ids=torch.tensor([0]))
    scale = penalty_scale(0.25 * env.max_episode_length * env.step_dt, 20.0, 0.1)
    assert 0.5 < scale < 0.6
    negative = [n for n in rm.active_terms if base[n] < 0]
    assert negative  # the check has teeth
    for name in rm.active_terms:
      want = base[name] * scale if base[name] < 0 else base[name]
      assert rm.get_term_cfg(name).weight == pytest.approx(want), name
    assert PENALTY_CURRICULUM_TERM in env.curriculum_manager.active_terms
  finally:
    env.close()


def test_baseline_scale_scales_mjlabs_terms_only():
  """0.5 halves every reward of mjlab's velocity task (angular tracking 2 -> 1, upright, pose,
  its penalties) and leaves Table I's terms and the levers' own at their weights."""
  from faststair.robots import robot_spec
  from faststair.tasks.stages import TABLE_I
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  base = stairs_env_cfg(robot_spec("g1"), PRETRAIN)
  before = {n: t.weight for n, t in base.rewards.items()}
  cfg = off(baseline_scale=0.5, feet_phase_weight=1.0).apply(base)
  assert cfg.rewards["track_angular_velocity"].weight == before["track_angular_velocity"] / 2
  for name, weight in before.items():
    want = weight if name in TABLE_I else 0.5 * weight
    assert cfg.rewards[name].weight == want, name
  assert cfg.rewards["track_linear_velocity"].weight == 1.0  # Table I's
  assert cfg.rewards[FEET_PHASE_TERM].weight == 1.0
  assert WalkLevers.from_json(off(baseline_scale=0.5).to_json()).baseline_scale == 0.5
  assert replace(WalkLevers(), baseline_scale=0.5).summary() == "baseline_scale=0.5"


def test_the_travel_gate_replaces_the_feet_phase_kernel():
  from faststair.robots import robot_spec
  from faststair.tasks import mdp
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  levers = off(feet_phase_weight=1.0, phase_travel_std=0.25)
  cfg = levers.apply(stairs_env_cfg(robot_spec("g1"), PRETRAIN))
  term = cfg.rewards[FEET_PHASE_TERM]
  assert term.func is mdp.feet_phase_travel_exp and term.weight == 1.0
  assert term.params == {"travel_std": 0.25, "apex": 0.09}
  assert WalkLevers.from_json(levers.to_json()) == levers
  # The summary names what differs from the recipe.
  assert replace(WalkLevers(), phase_travel_std=0.25).summary() == "phase_travel_std=0.25"


def test_yaw_rate_tracking_swaps_only_the_angular_kernel():
  from faststair.robots import robot_spec
  from faststair.tasks import mdp
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  base = stairs_env_cfg(robot_spec("g1"), PRETRAIN)
  before = base.rewards["track_angular_velocity"]
  weight, params = before.weight, dict(before.params)
  levers = off(yaw_rate_tracking=True)
  cfg = levers.apply(base)
  term = cfg.rewards["track_angular_velocity"]
  assert term.func is mdp.track_yaw_rate_exp
  assert term.weight == weight == 2.0 and term.params == params  # mjlab's weight and std
  assert WalkLevers.from_json(levers.to_json()) == levers
  assert replace(WalkLevers(), yaw_rate_tracking=False).summary() == "yaw_rate_tracking=False"


def test_levers_round_trip_through_json(tmp_path):
  levers = off(feet_phase_weight=1.5, penalty_curriculum=0.1)
  assert WalkLevers.from_json(levers.to_json()) == levers
  rsi = off(reference_init=0.3, motions=tmp_path)
  assert WalkLevers.from_json(rsi.to_json()) == rsi
  assert replace(WalkLevers(), feet_phase_weight=1.5).summary() == "feet_phase_weight=1.5"


def test_reference_init_is_the_last_reset_event(tmp_path):
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg
  from faststair.tasks.walk_levers import REFERENCE_INIT_TERM

  cfg = off(reference_init=0.25, motions=tmp_path).apply(stairs_env_cfg(robot_spec("g1"), PRETRAIN))
  resets = [name for name, term in cfg.events.items() if term.mode == "reset"]
  assert resets[-1] == REFERENCE_INIT_TERM and "reset_base" in resets[:-1]
  params = cfg.events[REFERENCE_INIT_TERM].params
  assert params["probability"] == 0.25 and params["motions_dir"] == tmp_path
