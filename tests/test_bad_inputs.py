"""Bad input through the user-facing commands: each refused before any simulation, with one
line that names the option or file (the table of issue 15's probes)."""

import dataclasses
import shutil

import pytest

from faststair.cli import main
from faststair.eval.mjlab_eval import EvalSuccessArgs, check_eval_args, parse_policies
from faststair.rl.contract import PolicyContract


@pytest.fixture(scope="module")
def files(tmp_path_factory, zero_policy):
  """A text file posing as ONNX, a truncated ONNX, and a checkpoint whose contract.json is another
  robot's (its observation count)."""
  tmp = tmp_path_factory.mktemp("bad")
  ckpt, onnx = zero_policy
  (tmp / "text.onnx").write_text("not a model\n")
  data = onnx.read_bytes()
  (tmp / "cut.onnx").write_bytes(data[: len(data) // 3])
  (tmp / "afile").write_text("x")
  wrong = tmp / "wrong" / "pretrain"
  wrong.mkdir(parents=True)
  shutil.copy(ckpt, wrong)
  contract = PolicyContract.of_checkpoint(ckpt)
  dims = (*contract.actor_obs_dims[:-1], contract.actor_obs_dims[-1] + 26)
  dataclasses.replace(contract, actor_obs_dims=dims).write(wrong)
  return {
    "ckpt": str(ckpt),
    "onnx": str(onnx),
    "text": str(tmp / "text.onnx"),
    "cut": str(tmp / "cut.onnx"),
    "file": str(tmp / "afile"),
    "dir": str(tmp),
    "wrong": str(wrong / "model_0.pt"),
  }


CASES = [
  # (argv, with {placeholders} from `files`, expected fragment of the one-line error)
  (["eval", "success", "--policy", "{ckpt}", "--out", "{file}"], "--out .*afile is a file"),
  (["eval", "success", "--policy", "{ckpt}", "--tread", "0"], r"--tread 0.0 is outside \[0.1"),
  (["eval", "success", "--policy", "{ckpt}", "--speeds", "nan"], "--speeds nan is outside"),
  (["eval", "success", "--policy", "{ckpt}", "--speeds", "50"], "--speeds 50.0 is outside"),
  (["eval", "success", "--policy", "{ckpt}", "--step-height", "2.0"], "--step-height 2.0 is"),
  (["eval", "foothold", "--policy", "{ckpt}", "--duration", "0"], "--duration 0.0 is outside"),
  (["eval", "foothold", "--policy", "{ckpt}", "--duration", "0.005"], "shorter than .*control"),
  (["eval", "velocity", "--policy", "{ckpt}", "--vx-range", "1", "0"], "low end is above"),
  (["eval", "velocity", "--policy", "{ckpt}", "--resample-s", "0"], r"--resample-s 0.0 .*\(0, inf"),
  (["eval", "success", "--policy", "{wrong}"], "weights do not match its policy contract"),
  (["sim2sim", "--policy", "{onnx}", "--duration", "0"], "--duration 0.0 is outside"),
  (["sim2sim", "--policy", "{onnx}", "--duration", "-1"], "--duration -1.0 is outside"),
  (["sim2sim", "--policy", "{onnx}", "--duration", "0.005"], "shorter than one control step"),
  (["eval", "velocity", "--policy", "{ckpt}", "--vx-range", "0", "9"], "--vx-range 9.0 is outside"),
  (["sim2sim", "--policy", "{onnx}", "--max-speed", "50"], "--max-speed 50.0 is outside"),
  (["sim2sim", "--policy", "{onnx}", "--gait-freq", "0"], "--gait-freq 0.0 is outside"),
  (
    ["sim2sim", "--policy", "{onnx}", "--engine", "mujoco", "--perception", "camera"],
    "--perception camera: the camera's depth rays run on --engine mjlab only",
  ),
  (["sim2sim", "--policy", "{text}"], "text.onnx is not a readable ONNX file"),
  (["sim2sim", "--policy", "{cut}"], "cut.onnx is not a readable ONNX file"),
  (["sim2sim", "--policy", "{ckpt}"], "is a torch checkpoint, not an ONNX policy: run `faststair"),
  (["bench", "policy", "--onnx", "{text}"], "text.onnx is not a readable ONNX file"),
  (["export", "{ckpt}", "--out", "{dir}"], "--out .* is a directory"),
  (["export", "{wrong}", "--out", "{dir}/w.onnx"], "weights do not match its policy contract"),
  (["export", "{dir}/missing.pt"], "checkpoint not found: .*missing.pt"),
  (["plot", "planner", "--out", "{dir}/p.png", "--swing-time", "0"], r"--swing-time 0.0 is out"),
  (["plot", "planner", "--out", "{dir}"], "--out .* is a directory; give a file name"),
  (["train", "pretrain", "--device", "cpu", "--run-dir", "{file}"], "afile is a file"),
  (["play", "{dir}/missing.pt"], "checkpoint .*missing.pt: no such file"),
  (["play", "{dir}"], "is a directory; give its model_<iter>.pt"),
  (["play", "{onnx}"], "is an exported ONNX policy; play runs the torch checkpoint"),
  (["play", "{file}"], "is not a FastStair checkpoint: no contract.json beside it"),
  (["play", "{wrong}"], "weights do not match its policy contract"),
  (["play", "{ckpt}", "--rise", "0.9"], r"--rise 0.9 is outside \(0, 0.5\] m"),
  (["play", "{ckpt}", "--num-envs", "0"], r"--num-envs 0 is outside \[1, 4096\]"),
  (["play", "{ckpt}", "--port", "70000"], r"--port 70000 is outside \[0, 65535\]"),
  (["play", "{ckpt}", "--speed", "nan"], "--speed nan is outside"),
  (["play", "{ckpt}", "--robot-description", "{dir}"], "the G1 comes with mjlab and takes no"),
  (["play", "{ckpt}", "--video", "{dir}/v.mp4", "--video-seconds", "0"], "--video-seconds 0.0 is"),
  (["play", "{ckpt}", "--video", "{dir}/v.mp4", "--video-seconds", "-2"], r"-2.0 is outside \(0,"),
  (["play", "{ckpt}", "--video", "{dir}/v.mp4", "--video-seconds", "0.01"], "shorter than the po"),
  (["play", "{ckpt}", "--video", "{file}/v.mp4"], "--video .*afile/v.mp4: .*afile is a file, not"),
  (["play", "{ckpt}", "--video", "{dir}"], "--video .* is a directory; give a file name"),
  (["play", "{ckpt}", "--video", "{dir}/v.avi"], "the video is an MP4, name it"),
  (["play", "{ckpt}", "--video", "{dir}/v.mp4", "--video-width", "300"], "--video-width 300 is"),
  (["plot", "episode", "--checkpoint", "{ckpt}", "--robot", "oli"], "trained for robot 'g1'"),
  (["play", "{ckpt}", "--video-seconds", "10"], "--video-seconds given without --video:"),
  (["eval", "success", "--policy", "{ckpt}", "--video-seconds", "2"], "given without --video-dir"),
  (["eval", "success", "--policy", "{ckpt}", "--video-dir", "{file}"], "--video-dir .*afile is a"),
  (
    ["eval", "success", "--policy", "{ckpt}", "--video-dir", "{dir}/v", "--video-seconds", "-1"],
    r"--video-seconds -1.0 is outside \(0, 3600\] s",
  ),
  (
    ["eval", "success", "--policy", "{ckpt}", "--video-dir", "{dir}/v", "--video-height", "100"],
    "--video-height 100 is not a multiple of 16",
  ),
  (["sim2sim", "--policy", "{onnx}", "--video", "{dir}"], "--video .* is a directory; give a file"),
  (["sim2sim", "--policy", "{onnx}", "--video", "{dir}/v.webm"], "the video is an MP4, name it"),
  (["sim2sim", "--policy", "{onnx}", "--video", "{file}/v.mp4"], "afile is a file, not a direc"),
  (["plot", "episode", "--checkpoint", "{wrong}"], "weights do not match its policy contract"),
  (["pipeline", "--device", "cpu", "--max-minutes", "0"], "--max-minutes must be > 0, got 0"),
  (
    ["pipeline", "--preset", "cpu", "--device", "cpu", "--disturbance-scale", "2"],
    r"--disturbance-scale must be in \[0, 1\], got 2",
  ),
  (["train", "pretrain", "--device", "cpu", "--threads", "0"], r"--threads must be in \[1, "),
  (["train", "pretrain", "--device", "cpu", "--threads", "999"], r"--threads must be in \[1, "),
  (
    ["train", "pretrain", "--device", "cpu", "--disturbance-scale", "1.5"],
    r"--disturbance-scale must be in \[0, 1\], got 1.5",
  ),
  (
    ["chunk", "run", "pretrain", "--device", "cpu", "--minutes", "5", "--disturbance-scale", "-1"],
    r"--disturbance-scale must be in \[0, 1\], got -1",
  ),
  (
    ["eval", "terminations", "--policy", "{ckpt}", "--disturbance-scales", "1", "1.5"],
    r"--disturbance-scales must be in \[0, 1\], got 1.5",
  ),
  (
    [
      "chunk",
      "run",
      "pretrain",
      "--device",
      "cpu",
      "--minutes",
      "5",
      "--gait-contact-weight",
      "20",
    ],
    r"--gait-contact-weight must be in \[0, 10\], got 20",
  ),
  (
    ["train", "pretrain", "--device", "cpu", "--ppo.epochs", "0"],
    "--ppo.epochs must be an integer",
  ),
  (
    ["train", "pretrain", "--device", "cpu", "--ppo.schedule", "fixed", "--ppo.desired-kl", "0.02"],
    "--ppo.desired-kl 0.02 needs the adaptive schedule",
  ),
  (["eval", "terminations", "--policy", "{ckpt}", "--num-robots", "0"], "--num-robots must be"),
  (["eval", "terminations", "--policy", "{dir}/none.pt"], "none.pt: no such checkpoint"),
  (["pipeline", "--device", "cpu", "--threads", "0"], r"--threads must be in \[1, "),
  (["bench", "env", "--device", "cpu", "--threads", "999"], r"--threads must be in \[1, "),
  (["bench", "learning", "--device", "cpu", "--threads", "0"], r"--threads must be in \[1, "),
  (["eval", "success", "--policy", "{ckpt}", "--threads", "0"], r"--threads must be in \[1, "),
  (
    ["eval", "success", "--policy", "{ckpt}", "--engine", "mujoco", "--perception", "camera"],
    "--perception camera: the camera's depth rays run on --engine mjlab only",
  ),
]


@pytest.fixture
def no_simulation(monkeypatch, tmp_path):
  """Any env or sim2sim model built is a failure: the checks must come first. Run from an
  empty directory, so default outputs (./eval, ./sim2sim) land nowhere that matters."""
  import mjlab.envs

  from faststair.sim2sim import runner

  def built(*_a, **_k):
    raise AssertionError("a simulation was built before the input was checked")

  monkeypatch.setattr(mjlab.envs.ManagerBasedRlEnv, "__init__", built)
  monkeypatch.setattr(runner.Sim2Sim, "__init__", built)
  monkeypatch.chdir(tmp_path)


@pytest.mark.parametrize(("argv", "expected"), CASES, ids=[" ".join(c[0][:2]) for c in CASES])
def test_bad_input_is_named(files, argv, expected, no_simulation, capsys):
  with pytest.raises(SystemExit, match=expected) as e:
    main([a.format(**files) for a in argv])
  assert str(e.value.code).startswith("faststair ") and ": error: " in str(e.value.code)
  assert "Traceback" not in capsys.readouterr().err  # the user's to fix: no bug report


def test_speeds_outside_the_trained_band_warn_once_each(files, tmp_path, capsys):
  args = EvalSuccessArgs(policy=[files["ckpt"]], speeds=(0.5, 2.0), out=tmp_path / "e")
  check_eval_args("success", args, parse_policies(args.policy))
  out = capsys.readouterr().out
  assert out.count("warning:") == 1
  assert "--speeds 2 is outside pretrain's (pretrain) trained v_x band [-0.3, 1]" in out
