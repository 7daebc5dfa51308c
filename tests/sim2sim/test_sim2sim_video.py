"""`sim2sim --video`: an MP4 of the one-env run at a real-time frame rate from a camera
that follows the robot, and a machine that cannot render (or a bad --video) refused before the
first control step."""

import mujoco
import numpy as np
import pytest

from faststair.rl.sim2sim_result import Sim2SimResult
from faststair.sim2sim.command import Sim2SimArgs
from faststair.sim2sim.runner import Sim2Sim
from faststair.utils.video import RendererUnavailable, read_mp4

SIZE = (320, 240)


def test_video_of_the_run(zero_policy, tmp_path):
  _, policy = zero_policy
  clip = tmp_path / "clip.mp4"
  w, h = SIZE
  # 1.2 s: the default pose tips forward and falls at about 1.4 s (test_sim2sim.py).
  res = Sim2SimArgs(
    policy=policy, duration=1.2, out=tmp_path, video=clip, video_width=w, video_height=h
  ).run()
  assert not res.fell
  frames, fps = read_mp4(clip)
  # 50 Hz control, 30 fps asked: a frame every 2nd step, 25 fps, 1.2 s -> 30 frames.
  assert fps == pytest.approx(25.0) and res.video.fps == pytest.approx(25.0)
  assert frames.shape == (30, h, w, 3) and res.video.frames == 30
  saved = Sim2SimResult.read(tmp_path / "stairs15.json").video
  assert saved.path == str(clip) and saved.render_ms_mean > 0
  # Lit, not blank: no frame is one colour or black (sky, checkered floor: std ~20).
  for f in frames:
    assert f.std() > 8 and 40 < f.mean() < 220
  # The robot tips forward and the tracking camera follows it: the view changes.
  first, last = frames[0].astype(float), frames[-1].astype(float)
  assert np.abs(last - first).mean() > 2.0
  # The camera keeps the robot in the middle of the frame: its black parts (head, hands,
  # feet) are the darkest pixels of the scene (sky, floor and stairs are lit), and they lie in
  # the middle quarter of the width.
  for f in (frames[0], frames[-1]):
    lum = f.max(axis=-1)
    darkest = lum <= np.partition(lum.ravel(), 25)[25]  # ~25 pixels of a 320 x 240 frame
    assert lum[darkest].max() < 65
    cols = np.nonzero(darkest)[1]
    assert abs(np.median(cols) - w / 2) < w / 8
    assert np.mean(np.abs(cols - w / 2) < w / 4) > 0.95


def _no_opengl(*args, **kwargs):
  raise AttributeError("'NoneType' object has no attribute 'eglQueryString'")


def test_no_renderer_is_refused_before_the_first_step(zero_policy, tmp_path, monkeypatch):
  _, policy = zero_policy
  steps = []
  monkeypatch.setenv("MUJOCO_GL", "egl")
  monkeypatch.setattr(mujoco, "Renderer", _no_opengl)
  monkeypatch.setattr(Sim2Sim, "step", lambda self: steps.append(self.time))
  with pytest.raises(RendererUnavailable, match=r"apt-get install libegl1 libgl1-mesa-dri"):
    Sim2SimArgs(policy=policy, duration=1.0, out=tmp_path, video=tmp_path / "v.mp4").run()
  assert steps == []
  assert sorted(p.name for p in tmp_path.iterdir()) == []  # no clip, no partial file


@pytest.mark.parametrize(
  ("options", "message"),
  [
    ({"video": "v.avi"}, r"v\.avi: the video is an MP4, name it \*\.mp4"),
    ({"video": "v.mp4", "video_width": 330}, r"--video-width 330 is not a multiple of 16"),
    ({"video": "v.mp4", "video_fps": 0.0}, r"--video-fps 0\.0 is outside \(0, 240\]"),
    ({"video": "dir.mp4"}, r"--video .*dir\.mp4 is a directory"),
    ({"video": "afile/v.mp4"}, r"--video .*afile/v\.mp4: .*afile is a file, not a directory"),
  ],
  ids=["not-mp4", "width", "fps", "directory", "parent-a-file"],
)
def test_bad_video_options_are_refused_before_the_run(
  zero_policy, tmp_path, monkeypatch, options, message
):
  _, policy = zero_policy
  (tmp_path / "dir.mp4").mkdir()
  (tmp_path / "afile").write_text("x")

  def built(*args, **kwargs):
    raise AssertionError("the simulator was built before --video was checked")

  monkeypatch.setattr(Sim2Sim, "__init__", built)
  options = {**options, "video": tmp_path / options["video"]}
  with pytest.raises((ValueError, OSError), match=message):
    Sim2SimArgs(policy=policy, out=tmp_path / "out", **options).run()
