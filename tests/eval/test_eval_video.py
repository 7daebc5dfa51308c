"""`eval --video-dir`: a clip per policy and condition from mjlab's offscreen renderer, listed
in results.json; without --video-dir no renderer is built, and a machine that cannot render is
refused before the first rollout."""

import mujoco
import pytest

from faststair.eval import mjlab_eval
from faststair.eval.mjlab_eval import EvalFootholdArgs, rollout
from faststair.eval.results import EvalResults
from faststair.utils.video import RendererUnavailable, read_mp4


def test_a_clip_per_policy_and_condition(zero_policy, tmp_path):
  ckpt, _ = zero_policy
  res = EvalFootholdArgs(
    policy=[f"hold={ckpt}"],
    num_robots=2,
    duration=1.5,
    speeds=(0.6,),
    device="cpu",
    video_dir=tmp_path / "clips",
    video_seconds=1.0,
    video_width=320,
    video_height=240,
    out=tmp_path / "out",
  ).run()
  clip = tmp_path / "clips" / "hold_0.6mps.mp4"
  assert res.policies["hold"].by_speed[0.6].video == str(clip)
  saved = EvalResults.read(tmp_path / "out" / "results.json")
  assert saved.policies["hold"].by_speed[0.6].video == str(clip)
  frames, fps = read_mp4(clip)
  # 50 Hz control, a frame every 2nd step: 25 fps, the first 1 s of the 1.5 s -> 25 frames.
  assert fps == pytest.approx(25.0)
  assert frames.shape == (25, 240, 320, 3)
  for f in frames:  # lit, not blank: the staircase's treads and risers, the robot
    assert f.std() > 15 and 30 < f.mean() < 230
  assert sorted(p.name for p in (tmp_path / "clips").iterdir()) == ["hold_0.6mps.mp4"]


class _Built(Exception):
  """Raised by the stand-in for `make_env` once it has seen its arguments."""


def test_a_renderer_only_with_video(zero_policy, tmp_path, monkeypatch):
  ckpt, _ = zero_policy
  modes = []

  def make_env(cfg, device, *, render_mode=None, **_):
    modes.append((render_mode, cfg.viewer.width, cfg.viewer.height, cfg.viewer.max_extra_envs))
    raise _Built

  monkeypatch.setattr("faststair.engines.make_env", make_env)
  args = EvalFootholdArgs(policy=[f"hold={ckpt}"], num_robots=2, device="cpu", out=tmp_path)
  for video in (None, tmp_path / "v.mp4"):
    with pytest.raises(_Built):
      rollout(args, ckpt, vx=(0.5, 0.5), video=video)
  default = modes[0][1:]
  assert modes == [(None, *default), ("rgb_array", 640, 480, 0)]


def test_no_renderer_is_refused_before_the_first_rollout(zero_policy, tmp_path, monkeypatch):
  ckpt, _ = zero_policy
  rollouts = []

  def no_opengl(*args, **kwargs):
    raise AttributeError("'NoneType' object has no attribute 'eglQueryString'")

  monkeypatch.setenv("MUJOCO_GL", "egl")
  monkeypatch.setattr(mujoco, "Renderer", no_opengl)
  monkeypatch.setattr(mjlab_eval, "rollout", lambda *a, **k: rollouts.append(a))
  args = EvalFootholdArgs(
    policy=[f"hold={ckpt}"], num_robots=2, device="cpu", video_dir=tmp_path, out=tmp_path
  )
  with pytest.raises(RendererUnavailable, match=r"apt-get install libegl1 libgl1-mesa-dri"):
    args.run()
  assert rollouts == []
