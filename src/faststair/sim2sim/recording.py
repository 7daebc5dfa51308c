"""`faststair sim2sim --video`: the one-env run rendered offscreen into an MP4.

A `mujoco.Renderer` (opened through `faststair.utils.video.open_renderer`, so a machine without
OpenGL is told which packages it lacks) draws the scene from a camera that tracks the robot's
base; one frame every k-th control step, k the whole number of control steps nearest to the
asked frame period, and the clip is written at exactly 1 / (k control_dt) fps, so it plays in
real time. The camera looks at the robot from its side: on stairs15 from -y (the flight
rises to the right of the frame), on the tower from outside the ring, its azimuth turning with
the robot's angle about the column so the column never comes between them and the steps ahead
climb to the right.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from faststair.terrain.scenes import TowerLayout
from faststair.utils.video import CloseOrAbort, Mp4Writer, open_renderer
from faststair.utils.video_options import (
  VIDEO_FPS,
  check_frame_size,
  check_video_path,
  frame_stride,
)


@dataclass(frozen=True, kw_only=True)
class CameraView:
  """Where the tracking camera sits relative to the robot's centre of mass."""

  distance: float
  """From the centre of mass [m]."""
  elevation: float
  """[deg], negative: from above."""
  azimuth: float
  """[deg] in the world frame (MuJoCo's: the camera looks along azimuth 90 = +y), or, on the
  tower, added to the robot's angle about the column."""


VIEWS = {
  # 5 m from the side at 12 deg: the 1.5 m flight, its landing and the robot's legs in frame.
  "stairs15": CameraView(distance=5.0, elevation=-12.0, azimuth=90.0),
  # From outside the ring and a little behind (-30 deg), 25 deg down: the robot and the
  # spiral rising ahead of it.
  "tower": CameraView(distance=6.0, elevation=-25.0, azimuth=180.0 - 30.0),
}


class SimVideo(CloseOrAbort):
  """The MP4 of one `Sim2Sim` run: `frame(step)` before each control step, `close()` at the end
  (or use it as a context manager: an error leaves no file)."""

  def __init__(
    self, sim, scene: str, path: Path, *, width: int, height: int, fps: float = VIDEO_FPS
  ):
    check_video_path(path)
    check_frame_size(width, height)
    if scene not in VIEWS:
      raise ValueError(f"no camera view for the scene {scene!r}; scenes: {sorted(VIEWS)}")
    self.sim, self.view = sim, VIEWS[scene]
    self.stride = frame_stride(sim.control_dt, fps)
    self.fps = 1.0 / (self.stride * sim.control_dt)
    model = sim.model
    # The offscreen framebuffer must hold the frame (mjlab's scene asks 1920 x 1080).
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    # No multisampling: on Mesa's software rasteriser (a machine without a GPU) 4x MSAA takes
    # 2.3x the time per frame (140 vs 60 ms of CPU at 640 x 480, mostly the G1's 390k mesh
    # faces) for edges that barely differ at video sizes.
    model.vis.quality.offsamples = 0
    self.renderer = open_renderer(lambda: mujoco.Renderer(model, height, width))
    # No shadows or reflections (mjlab's scene lights cast shadows, its floor reflects): on a
    # software rasteriser they take 3x and 1.7x the time per frame.
    self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
    try:
      self.writer = Mp4Writer(path, self.fps)
    except Exception:
      self.renderer.close()
      raise
    self.camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, self.camera)
    self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    self.camera.trackbodyid = sim.base_body
    self.camera.distance = self.view.distance
    self.camera.elevation = self.view.elevation
    self.render_s = 0.0
    """Seconds spent rendering and encoding."""

  @property
  def frames(self) -> int:
    return self.writer.frames

  def frame(self, step: int) -> None:
    """Render the current state if control step `step` (0-based, not yet taken) starts a
    frame period."""
    if step % self.stride:
      return
    start = time.perf_counter()
    azimuth = self.view.azimuth
    if isinstance(self.sim.layout, TowerLayout):
      x, y = self.sim.data.qpos[0:2]
      azimuth += math.degrees(math.atan2(y, x))
    self.camera.azimuth = azimuth
    self.renderer.update_scene(self.sim.data, self.camera)
    self.writer.append(np.asarray(self.renderer.render()))
    self.render_s += time.perf_counter() - start

  def close(self) -> Path:
    try:
      return self.writer.close()
    finally:
      self.renderer.close()

  def abort(self) -> None:
    self.writer.abort()
    self.renderer.close()
