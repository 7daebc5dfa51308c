"""The control rate is the robot's (`RobotSpec.control_dt`): the G1 at mjlab's 50 Hz, Oli at the
paper's 100 Hz, in the stair task, in Oli's velocity task, in the policy contract, in the ONNX
metadata and in sim2sim; a period that is no whole number of physics steps is refused."""

from __future__ import annotations

import dataclasses

import pytest

from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN

PHYSICS_DT = 0.005


@pytest.fixture(scope="module")
def oli(oli_description):
  return robot_spec("oli", oli_description)


def _step_dt(cfg) -> float:
  """What mjlab's `ManagerBasedRlEnv.step_dt` is for this config."""
  return cfg.sim.mujoco.timestep * cfg.decimation


def test_stair_tasks_run_at_the_robots_rate(oli):
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  g1 = robot_spec("g1")
  for play in (False, True):
    g1_cfg, oli_cfg = stairs_env_cfg(g1, play=play), stairs_env_cfg(oli, play=play)
    assert g1_cfg.sim.mujoco.timestep == oli_cfg.sim.mujoco.timestep == PHYSICS_DT
    assert (g1_cfg.decimation, _step_dt(g1_cfg)) == (4, pytest.approx(0.02))
    assert (oli_cfg.decimation, _step_dt(oli_cfg)) == (2, pytest.approx(0.01))


def test_olis_velocity_task_runs_at_100_hz_beside_the_g1s_50(oli):
  # Oli's velocity task is its baseline and `bench env`'s reference: at the stair task's rate.
  assert _step_dt(oli.velocity_env_cfg(False)) == pytest.approx(0.01)
  assert _step_dt(oli.velocity_env_cfg(True)) == pytest.approx(0.01)
  assert _step_dt(robot_spec("g1").velocity_env_cfg(False)) == pytest.approx(0.02)


def test_a_period_that_is_no_whole_number_of_physics_steps_is_refused():
  from faststair.robots.spec import control_decimation
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  odd = dataclasses.replace(robot_spec("g1"), control_dt=0.012)
  with pytest.raises(ValueError, match=r"control_dt 0.012 s is not a whole number .* 0.005 s"):
    stairs_env_cfg(odd)
  with pytest.raises(ValueError, match="not a whole number"):
    control_decimation(0.001, PHYSICS_DT)  # shorter than one physics step
  assert control_decimation(0.01, PHYSICS_DT) == 2


def test_the_contract_refuses_a_task_stepping_at_another_rate(oli):
  from types import SimpleNamespace

  from faststair.rl.contract import PolicyContract

  env = SimpleNamespace(
    observation_manager=SimpleNamespace(active_terms={"actor": []}), step_dt=0.02
  )
  with pytest.raises(ValueError, match=r"steps every 0.02 s, robot 'oli' .* every 0.01 s"):
    PolicyContract.from_env(oli, PRETRAIN, env, None, {})


def test_olis_export_says_100_hz_and_sim2sim_runs_it_there(oli_zero_policy):
  from faststair.rl.export import PolicyMetadata
  from faststair.sim2sim.runner import Sim2Sim

  ckpt, policy = oli_zero_policy
  from faststair.rl.contract import PolicyContract

  control = PolicyContract.of_checkpoint(ckpt).control
  assert control.control_dt == pytest.approx(0.01) and control.decimation == 2
  meta = PolicyMetadata.from_onnx(policy)
  # The contract's rate, and the 100 Hz a robot-side driver reads.
  assert meta.control == control and meta.to_onnx_props()["control_rate_hz"] == "100.0"
  assert (meta.control.physics_dt, meta.control.hz) == (pytest.approx(PHYSICS_DT), 100.0)
  sim = Sim2Sim(policy, "stairs15")
  assert (sim.control_dt, sim.decimation) == (pytest.approx(0.01), 2)
  # One control step: two physics steps (the engine's clock) and one 10 ms tick of the task's
  # gait clock.
  start = float(sim.env.sim.data.time[0])
  sim.step()
  sim.close()
  assert float(sim.env.sim.data.time[0]) - start == pytest.approx(0.01, abs=1e-6)
  assert sim.time == pytest.approx(0.01) and sim.phase == pytest.approx(sim.gait_freq * 0.01)


def test_the_g1s_export_stays_at_50_hz(zero_policy):
  from faststair.rl.export import PolicyMetadata
  from faststair.sim2sim.runner import Sim2Sim

  _, policy = zero_policy
  meta = PolicyMetadata.from_onnx(policy)
  assert (meta.control.hz, meta.control.decimation) == (50.0, 4)
  sim = Sim2Sim(policy, "stairs15")
  start = float(sim.env.sim.data.time[0])
  sim.step()
  sim.close()
  assert sim.decimation == 4
  assert float(sim.env.sim.data.time[0]) - start == pytest.approx(0.02, abs=1e-6)


def test_sim2sim_refuses_a_rate_it_cannot_run(zero_policy, tmp_path, with_metadata):
  from faststair.sim2sim.runner import Sim2Sim

  _, policy = zero_policy
  with_metadata(policy, tmp_path / "odd.onnx", control_dt=0.012)
  with pytest.raises(ValueError, match="control_dt 0.012 s is not a whole number"):
    Sim2Sim(tmp_path / "odd.onnx", "stairs15")
  # A decimation that disagrees with control_dt / physics_dt: the metadata contradicts itself.
  with_metadata(policy, tmp_path / "mixed.onnx", decimation=2)
  with pytest.raises(ValueError, match=r"mixed\.onnx: decimation 2 does not match control_dt 0.02"):
    Sim2Sim(tmp_path / "mixed.onnx", "stairs15")


def test_a_contract_refuses_a_rate_that_is_no_whole_number_of_physics_steps():
  from faststair.rl.contract import ControlRate

  with pytest.raises(ValueError, match="not a whole number"):
    ControlRate(control_dt=0.012, physics_dt=PHYSICS_DT, decimation=2)
  with pytest.raises(ValueError, match="decimation 3 does not match"):
    ControlRate(control_dt=0.01, physics_dt=PHYSICS_DT, decimation=3)
  assert ControlRate(control_dt=0.01, physics_dt=PHYSICS_DT, decimation=2).hz == 100.0


def test_bench_policy_budget_is_the_policys_control_period(oli_zero_policy, capsys):
  from faststair.bench.policy import BenchPolicyArgs

  _, policy = oli_zero_policy
  res = BenchPolicyArgs(onnx=policy, runs=20, warmup=2).run()
  assert res["control_dt_s"] == pytest.approx(0.01) and res["budget_us"] == pytest.approx(1e4)
  assert "budget 10 ms at 100 Hz" in capsys.readouterr().out


def test_a_checkpoint_of_another_rate_is_refused_before_training_starts(zero_policy, tmp_path):
  """A G1 stage-1 checkpoint whose contract says 100 Hz cannot initialise a 50 Hz expert: the
  error names the file and both rates, before any env is built."""
  import shutil

  from faststair.rl.contract import ControlRate, PolicyContract
  from faststair.rl.train import TrainExpertLowArgs

  src = zero_policy[0].parent
  moved = tmp_path / "pretrain"
  shutil.copytree(src, moved)
  contract = PolicyContract.read(moved / "contract.json")
  rate = ControlRate(control_dt=0.01, physics_dt=PHYSICS_DT, decimation=2)
  dataclasses.replace(contract, control=rate).write(moved)
  args = TrainExpertLowArgs(
    init=moved / zero_policy[0].name, run_dir=tmp_path / "run", device="cpu", num_envs=1
  )
  with pytest.raises(ValueError, match=r"0\.01 s control period \(100 Hz\).*0\.02 s \(50 Hz\)"):
    args.run()
  assert not (tmp_path / "run").exists()
