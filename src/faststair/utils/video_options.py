"""What `faststair sim2sim --video` and `faststair eval --video` share: their options' checks,
made before anything is simulated, and the frame rate of a clip that plays in real time (the
renderer's probe is `faststair.utils.video.probe_renderer`)."""

from __future__ import annotations

from pathlib import Path

VIDEO_FPS = 30.0
"""The frame rate a clip is asked for; the clip gets the nearest whole division of the
control rate (`frame_stride`): 25 fps at the G1's 50 Hz, 33.3 fps at Oli's 100 Hz."""


def check_frame_size(width: int, height: int) -> None:
  """A frame size H.264 encodes as it is: whole 16-pixel macroblocks (imageio would rescale
  other sizes), 16 to 4096 pixels."""
  from faststair.utils.checks import require_range

  for option, value in (("--video-width", width), ("--video-height", height)):
    require_range(option, value, 16, 4096, unit="pixels")
    if value % 16:
      lo = value // 16 * 16
      raise ValueError(
        f"{option} {value} is not a multiple of 16 (H.264's macroblock): use {lo} or {lo + 16}"
      )


def check_video_path(path: Path) -> Path:
  """An MP4 path in a writable directory (created); touches no file."""
  from faststair.utils.checks import output_file

  if Path(path).suffix.lower() != ".mp4":
    raise ValueError(f"--video {path}: the video is an MP4, name it *.mp4")
  return output_file("--video", Path(path))


def frame_stride(control_dt: float, fps: float = VIDEO_FPS) -> int:
  """Control steps per video frame: the whole number nearest to 1 / (fps control_dt), >= 1;
  the clip is then written at 1 / (stride control_dt) fps, real time."""
  from faststair.utils.checks import require_range

  require_range("--video-fps", fps, 0.0, 240.0, lo_open=True, unit="fps")
  return max(1, round(1.0 / (fps * control_dt)))


def refuse_unused(args, options: tuple[str, ...], used: bool) -> None:
  """Options of a recording given without ``--video`` (changed from their defaults): an error
  naming them, not settings ignored unannounced."""
  import dataclasses

  if used:
    return
  defaults = {f.name: f.default for f in dataclasses.fields(args)}
  changed = [name for name in options if getattr(args, name) != defaults[name]]
  if changed:
    flags = ", ".join("--" + name.replace("_", "-") for name in changed)
    raise ValueError(f"{flags} given without --video: they set the recording only")
