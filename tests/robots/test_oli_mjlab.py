"""LimX Oli in mjlab and through every command: the robot spec is measured off the model, the
entity has the 31 actuators in order, the robot stands for a second at its default pose in
MuJoCo Warp and in plain MuJoCo (sim2sim), and train/export/eval/bench/registry take
``--robot oli``. Everything here skips when the description is absent."""

import os
import subprocess
import sys

import numpy as np
import pytest

from faststair.robots import robot_spec
from faststair.robots.oli import OLI_DESCRIPTION_ENV, OLI_JOINTS, joint_limits
from faststair.robots.oli_mjlab import oli_stance


@pytest.fixture(scope="module")
def oli(oli_description):
  return robot_spec("oli", oli_description)


def test_planner_and_base_height_are_measured_off_the_model(oli):
  stance = oli_stance(oli.description)
  assert oli.planner.z0 == pytest.approx(stance.com_height, abs=5e-4)
  assert oli.planner.step_width == oli.planner.pelvis_width
  assert oli.planner.step_width == pytest.approx(stance.step_width, abs=5e-4)
  assert oli.planner.foot_size == (0.26, 0.094)  # the MJCF's sole box: 2 x (0.13, 0.047)
  assert oli.base_height == pytest.approx(stance.base_height, abs=5e-4)
  # Oli is taller than the G1 (CoM 0.67 m): a 1.65 m humanoid's CoM stands ~0.85 m high.
  assert 0.80 < oli.planner.z0 < 0.90 and 0.85 < oli.base_height < 0.92


def test_entity_has_31_actuators_in_the_documented_order(oli):
  from mjlab.entity import Entity

  model = Entity(oli.entity_cfg()).spec.compile()
  assert [model.actuator(i).name for i in range(model.nu)] == list(OLI_JOINTS)
  hip = model.actuator("left_hip_pitch_joint").id
  ankle = model.actuator("left_ankle_pitch_joint").id
  assert model.actuator_gainprm[hip, 0] == pytest.approx(557.63, abs=0.01)
  assert tuple(model.actuator_forcerange[ankle]) == (-42.0, 42.0)


def test_stands_for_a_second_in_mjlab(oli, default_pose_rollout):
  traj = default_pose_rollout(oli, round(1.0 / oli.control_dt))  # 100 x 10 ms
  z0 = oli.base_height
  assert np.all(traj[:, 1] > z0 - 0.08)  # PD sag under 54 kg, no collapse
  assert abs(traj[-1, 0]) < 0.05  # no tipping
  assert abs(traj[-1, 1] - traj[-10, 1]) < 0.005  # settled


def test_the_elevation_map_sees_the_ground_not_the_robot(oli, flat_env):
  import torch

  env = flat_env(oli)
  env.step(torch.zeros(1, env.action_manager.total_action_dim))
  heights = env.command_manager.get_term("foothold").heights_w[0]
  env.close()
  # Flat ground at z = 0 in every one of the 37 x 25 cells, the ones under the robot included
  # (Oli's collision geoms sit in mjlab's group 3, the rays see group 0).
  assert heights.shape == (37, 25)
  assert torch.isfinite(heights).all() and heights.abs().max() < 1e-3


def test_sim2sim_stands_and_follows_mjlab(oli, oli_zero_policy, default_pose_rollout):
  from faststair.sim2sim.runner import Sim2Sim

  _, policy = oli_zero_policy
  sim = Sim2Sim(policy, "stairs15")
  assert sim.robot.name == "oli" and sim.act_names == list(OLI_JOINTS)
  plain = []
  for _ in range(50):
    sim.step()
    plain.append(sim.base_pos()[[0, 2]].copy())
  assert not sim.fallen()
  sim.close()
  warp = default_pose_rollout(oli, 50)
  np.testing.assert_allclose(np.array(plain), warp, atol=0.02)


def test_export_records_the_robot_and_its_description(oli_zero_policy, oli_description):
  from faststair.rl.export import PolicyMetadata

  ckpt, policy = oli_zero_policy
  from faststair.rl.contract import PolicyContract

  contract = PolicyContract.of_checkpoint(ckpt)
  assert contract.robot == "oli" and contract.robot_description == str(oli_description)
  assert contract.action_joint_names == tuple(OLI_JOINTS)
  meta = PolicyMetadata.from_onnx(policy)
  # The URDF's limits travel to deployment, in the metadata's joint order.
  urdf = joint_limits(oli_description / "urdf" / "HU_D04_01.urdf")
  assert meta.joint_names == tuple(OLI_JOINTS)
  assert meta.joint_effort_limits == tuple(urdf[n][0] for n in OLI_JOINTS)
  assert meta.joint_velocity_limits == tuple(urdf[n][1] for n in OLI_JOINTS)
  assert meta.robot == "oli"
  assert meta.robot_description == str(oli_description)


def test_sim2sim_names_a_moved_description(oli_zero_policy, tmp_path):
  from faststair.sim2sim.runner import Sim2Sim

  _, policy = oli_zero_policy
  with pytest.raises(FileNotFoundError, match=str(tmp_path / "gone")):
    Sim2Sim(policy, "stairs15", robot_description=tmp_path / "gone")
  with pytest.raises(ValueError, match="exported for robot 'oli', --robot is 'g1'"):
    Sim2Sim(policy, "stairs15", robot="g1")


def test_export_takes_the_robot_options(oli_zero_policy, oli_description, tmp_path):
  import shutil

  from faststair.cli import main
  from faststair.rl.export import PolicyMetadata

  ckpt, _ = oli_zero_policy
  moved = tmp_path / "moved" / "HU_D04_description"
  shutil.copytree(oli_description, moved)
  out = tmp_path / "oli.onnx"
  main(["export", str(ckpt), "--out", str(out), "--robot", "oli"])
  assert PolicyMetadata.from_onnx(out).robot_description == str(oli_description)
  main(["export", str(ckpt), "--out", str(out), "--robot-description", str(moved)])
  assert PolicyMetadata.from_onnx(out).robot_description == str(moved)
  with pytest.raises(SystemExit):  # "trained for robot 'oli', --robot is 'g1'"
    main(["export", str(ckpt), "--out", str(tmp_path / "x.onnx"), "--robot", "g1"])
  assert not (tmp_path / "x.onnx").exists()


def test_train_through_the_cli(oli_description, tmp_path, monkeypatch):
  from faststair.cli import main

  monkeypatch.delenv(OLI_DESCRIPTION_ENV, raising=False)
  common = ["--num-envs", "2", "--device", "cpu", "--run-dir", str(tmp_path)]
  main(
    ["train", "pretrain", "--robot", "oli", "--robot-description", str(oli_description)]
    + ["--iterations", "1", *common]
  )
  from faststair.rl.contract import PolicyContract

  contract = PolicyContract.read(tmp_path / "pretrain" / "contract.json")
  assert contract.robot == "oli" and contract.action_dim == 31
  assert (tmp_path / "pretrain" / "model_0.pt").is_file()
  # Resuming finds the description the run recorded: no option, no environment variable.
  main(["train", "pretrain", "--robot", "oli", "--iterations", "2", "--resume", *common])
  assert (tmp_path / "pretrain" / "model_1.pt").is_file()


def test_eval_defaults_to_the_papers_25_cm_stairs(oli_zero_policy, tmp_path):
  from faststair.eval.mjlab_eval import EvalSuccessArgs

  ckpt, _ = oli_zero_policy
  args = EvalSuccessArgs(
    policy=[str(ckpt)], robot="oli", num_robots=2, duration=0.4, speeds=(0.5,), out=tmp_path
  )
  assert args.step_height == 0.25
  res = args.run()
  assert res.setup.step_height == 0.25 and res.options["robot"] == "oli"
  # Holding the default pose, no robot climbs out of the pit in 0.4 s.
  assert res.policies["pretrain"].by_speed[0.5].success_ratio == 0.0
  with pytest.raises(ValueError, match="trained for 'oli', --robot is 'g1'"):
    EvalSuccessArgs(policy=[str(ckpt)], num_robots=2, duration=0.2, out=tmp_path).run()


def test_bench_env_reports_oli_beside_the_g1(oli_description, capsys):
  from faststair.bench.env import BenchEnvArgs

  res = BenchEnvArgs(
    robot="oli", robot_description=oli_description, num_envs=2, steps=2, warmup=1, device="cpu"
  ).run()
  # --engine auto on a CPU: the stair task on mjlab and on the MuJoCo C engine (Oli's closed
  # ankle and waist linkages included).
  assert set(res.tasks) == {
    "FastStair-Velocity-Rough-OLI",
    "FastStair-Pretrain-OLI",
    "FastStair-Pretrain-OLI (mujoco)",
  }
  assert set(res.g1.tasks) == {
    "Mjlab-Velocity-Rough-Unitree-G1",
    "FastStair-Pretrain-G1",
    "FastStair-Pretrain-G1 (mujoco)",
  }
  assert res.tasks["FastStair-Pretrain-OLI (mujoco)"].env_steps_per_s > 0
  ours = res.tasks["FastStair-Pretrain-OLI"].env_steps_per_s
  ref = res.g1.tasks["FastStair-Pretrain-G1"].env_steps_per_s
  assert res.g1.faststair_throughput_vs_g1 == pytest.approx(ours / ref)
  assert "oli/g1" in capsys.readouterr().out


def test_mjlab_lists_olis_tasks_when_the_description_is_set(oli_description):
  code = (
    "import mjlab.tasks\n"
    "from mjlab.tasks.registry import list_tasks\n"
    "print(' '.join(t for t in list_tasks() if 'OLI' in t))\n"
  )
  env = {**os.environ, OLI_DESCRIPTION_ENV: str(oli_description)}
  res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
  assert res.returncode == 0, res.stderr[-2000:]
  ids = res.stdout.strip().splitlines()[-1].split()
  for task in ("FastStair-Pretrain-OLI", "FastStair-Lora-OLI-Play", "FastStair-Velocity-Rough-OLI"):
    assert task in ids


def test_missing_description_is_named(monkeypatch, tmp_path):
  from faststair.cli import main

  monkeypatch.delenv(OLI_DESCRIPTION_ENV, raising=False)
  with pytest.raises(FileNotFoundError, match="pass --robot-description PATH"):
    robot_spec("oli")
  with pytest.raises(ValueError, match="the G1 comes with mjlab"):
    robot_spec("g1", tmp_path)
  with pytest.raises(SystemExit) as e:
    main(["train", "pretrain", "--robot", "oli", "--robot-description", str(tmp_path / "nope")])
  assert e.value.code != 0
