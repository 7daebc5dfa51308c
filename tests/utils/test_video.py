"""MP4s written and read back, and a machine that cannot render told what to install."""

from __future__ import annotations

import numpy as np
import pytest

from faststair.utils.video import Mp4Writer, RendererUnavailable, open_renderer, read_mp4, write_mp4


def _frames(n: int = 12, h: int = 64, w: int = 96) -> list[np.ndarray]:
  """A white square moving right over black: every frame differs from the last."""
  out = []
  for i in range(n):
    f = np.zeros((h, w, 3), np.uint8)
    f[20:40, 4 * i : 4 * i + 20] = 255
    out.append(f)
  return out


def test_frames_round_trip(tmp_path):
  path = write_mp4(_frames(), tmp_path / "clip.mp4", fps=25)
  frames, fps = read_mp4(path)
  assert frames.shape == (12, 64, 96, 3) and fps == pytest.approx(25)
  # Lossy, but the square is where it was drawn: bright inside, dark well outside.
  assert frames[5, 25:35, 24:36].mean() > 200 and frames[5, 25:35, 60:90].mean() < 30
  assert not list(tmp_path.glob(".*.partial.mp4"))


def test_a_failed_recording_leaves_no_file(tmp_path):
  with pytest.raises(RuntimeError, match="boom"), Mp4Writer(tmp_path / "cut.mp4", 25) as w:
    w.append(_frames(1)[0])
    raise RuntimeError("boom")
  assert list(tmp_path.iterdir()) == []
  with (
    pytest.raises(ValueError, match=r"\[H, W, 3\] uint8"),
    Mp4Writer(tmp_path / "x.mp4", 25) as w,
  ):
    w.append(np.zeros((4, 4), np.float32))
  with pytest.raises(ValueError, match="name it \\*.mp4"):
    Mp4Writer(tmp_path / "clip.avi", 25)


def test_no_opengl_names_the_packages(monkeypatch):
  monkeypatch.setenv("MUJOCO_GL", "egl")

  def no_display():
    raise AttributeError("'NoneType' object has no attribute 'eglQueryString'")

  with pytest.raises(RendererUnavailable, match=r"apt-get install libegl1 libgl1-mesa-dri"):
    open_renderer(no_display)
  monkeypatch.setenv("MUJOCO_GL", "osmesa")
  with pytest.raises(RendererUnavailable, match=r"MUJOCO_GL=osmesa.*install libosmesa6"):
    open_renderer(no_display)
