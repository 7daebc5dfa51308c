"""Offscreen rendering and MP4 files: what every ``--video`` of FastStair goes through.

MuJoCo renders offscreen through EGL (mjlab's default, ``MUJOCO_GL=egl``) or OSMesa
(``MUJOCO_GL=osmesa``); on a machine without a GPU both run on Mesa's software rasteriser. A
machine without those libraries gets `RendererUnavailable`, naming the Debian packages, not a
traceback from inside PyOpenGL. MP4s are written with imageio's ffmpeg (the binary ships with
the ``imageio-ffmpeg`` wheel mjlab depends on): H.264, yuv420p, so any browser plays them.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:  # the CLI imports `RendererUnavailable` from here: no numpy on --help
  import numpy as np

R = TypeVar("R")

PACKAGES = {
  "egl": "libegl1 libgl1-mesa-dri",
  "osmesa": "libosmesa6",
}
"""``MUJOCO_GL`` -> the Debian packages its offscreen rendering needs."""


class RendererUnavailable(RuntimeError):
  """No offscreen OpenGL context could be made on this machine."""


def open_renderer(make: Callable[[], R]) -> R:
  """``make()`` (a ``mujoco.Renderer`` or anything that creates one); a failure to get an
  OpenGL context is a `RendererUnavailable` that names the packages to install."""
  gl = os.environ.get("MUJOCO_GL", "egl")
  try:
    return make()
  except Exception as e:  # PyOpenGL and MuJoCo raise many exception types for a missing GL
    pkgs = PACKAGES.get(gl)
    fix = (
      f"install {pkgs} (Debian/Ubuntu: apt-get install {pkgs})"
      if pkgs
      else "set MUJOCO_GL=egl or MUJOCO_GL=osmesa"
    )
    other = "osmesa" if gl == "egl" else "egl"
    raise RendererUnavailable(
      f"no offscreen renderer (MUJOCO_GL={gl}: {e.__class__.__name__}: {str(e)[:160]}); "
      f"{fix}, or try MUJOCO_GL={other} with {PACKAGES[other]}"
    ) from None


def probe_renderer() -> None:
  """Open and close a tiny offscreen renderer: a machine that cannot render is a
  `RendererUnavailable` naming what to install, raised before a run
  rather than after it."""
  import mujoco

  model = mujoco.MjModel.from_xml_string("<mujoco/>")
  open_renderer(lambda: mujoco.Renderer(model, 16, 16)).close()


class CloseOrAbort:
  """A recording as a context manager: `close()` (keep it) when the block ends cleanly,
  `abort()` (drop it) when it raises."""

  def close(self):
    raise NotImplementedError

  def abort(self) -> None:
    raise NotImplementedError

  def __enter__(self):
    return self

  def __exit__(self, exc_type, exc, tb) -> None:
    if exc_type is None:
      self.close()
    else:
      self.abort()


class Mp4Writer(CloseOrAbort):
  """Frames ``[H, W, 3]`` uint8 appended one at a time to an MP4 at `fps`; written to a
  temporary beside `path` and renamed into place on a clean close (a run cut short leaves no
  half file under the name)."""

  def __init__(self, path: Path, fps: float):
    import imageio.v2 as imageio

    from faststair.utils.video_options import check_video_path

    self.path = check_video_path(path)
    if not fps > 0:
      raise ValueError(f"video fps must be > 0, got {fps}")
    self.path.parent.mkdir(parents=True, exist_ok=True)
    self._tmp = self.path.with_name(f".{self.path.stem}.partial.mp4")
    self.frames = 0
    self._writer = imageio.get_writer(
      self._tmp, fps=fps, codec="libx264", pixelformat="yuv420p", macro_block_size=16
    )

  def append(self, frame: np.ndarray) -> None:
    if frame.ndim != 3 or frame.shape[2] != 3 or str(frame.dtype) != "uint8":
      raise ValueError(f"a video frame is [H, W, 3] uint8, got {frame.shape} {frame.dtype}")
    self._writer.append_data(frame)
    self.frames += 1

  def close(self) -> Path:
    self._writer.close()
    if self.frames == 0:
      self._tmp.unlink(missing_ok=True)
      raise ValueError(f"{self.path}: no frame was rendered")
    os.replace(self._tmp, self.path)
    return self.path

  def abort(self) -> None:
    self._writer.close()
    self._tmp.unlink(missing_ok=True)


def write_mp4(frames: Iterable[np.ndarray], path: Path, fps: float) -> Path:
  """Every frame of `frames` into the MP4 `path`; returns it."""
  with Mp4Writer(path, fps) as writer:
    for frame in frames:
      writer.append(frame)
  return Path(path)


def read_mp4(path: Path) -> tuple[np.ndarray, float]:
  """``(frames [N, H, W, 3] uint8, fps)`` of an MP4 (for checks and tests)."""
  import imageio.v2 as imageio
  import numpy as np

  reader = imageio.get_reader(Path(path))
  try:
    fps = float(reader.get_meta_data()["fps"])
    return np.stack([np.asarray(f) for f in reader]), fps
  finally:
    reader.close()
