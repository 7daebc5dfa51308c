"""What the recording commands share: their video options' checks, made before anything is
simulated, and the frame rate of a clip that plays in real time (the renderer's probe is
`faststair.utils.video.probe_renderer`).

One convention: a command that writes one clip takes ``--video PATH`` (an ``.mp4``:
`faststair play`, `faststair sim2sim`), one that writes several takes ``--video-dir DIR`` (a
clip per policy and condition inside: `faststair eval`); lengths are seconds (``--duration``,
``--video-seconds``), never steps; ``--video-width``/``--video-height`` are the frames' size.
"""

from __future__ import annotations

from pathlib import Path

from faststair.utils.errors import FastStairInputError, InputIsADirectory, InputNotADirectory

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
      raise FastStairInputError(
        f"{option} {value} is not a multiple of 16 (H.264's macroblock): use {lo} or {lo + 16}"
      )


def check_video_path(path: Path, option: str = "--video") -> Path:
  """An MP4 file name (not a directory, ``*.mp4``) in a writable directory (created, unless a
  file stands where a directory would); touches no file. Each error names `option` and `path`."""
  from faststair.utils.checks import output_file

  path = Path(path)
  if path.is_dir():  # before the suffix, which a directory's name lacks
    raise InputIsADirectory(f"{option} {path} is a directory; give a file name")
  for parent in path.parents:
    if parent.exists() and not parent.is_dir():
      raise InputNotADirectory(f"{option} {path}: {parent} is a file, not a directory")
  if path.suffix.lower() != ".mp4":
    raise FastStairInputError(f"{option} {path}: the video is an MP4, name it *.mp4")
  return output_file(option, path)


def check_video_dir(path: Path, option: str = "--video-dir") -> Path:
  """A directory for several clips: writable (created), not a file nor under one."""
  from faststair.utils.checks import output_dir

  return output_dir(option, Path(path))


def check_video_seconds(seconds: float, control_dt: float | None = None) -> float:
  """A clip's length ``--video-seconds`` [s]: in (0, 3600], and (given the policy's control
  period `control_dt`) at least one control step, so the clip has a frame."""
  from faststair.utils.checks import require_range

  require_range("--video-seconds", seconds, 0.0, 3600.0, lo_open=True, unit="s")
  if control_dt is not None and seconds < control_dt:
    raise FastStairInputError(
      f"--video-seconds {seconds} is shorter than the policy's control step ({control_dt} s)"
    )
  return float(seconds)


def frame_stride(control_dt: float, fps: float = VIDEO_FPS) -> int:
  """Control steps per video frame: the whole number nearest to 1 / (fps control_dt), >= 1;
  the clip is then written at 1 / (stride control_dt) fps, real time."""
  from faststair.utils.checks import require_range

  require_range("--video-fps", fps, 0.0, 240.0, lo_open=True, unit="fps")
  return max(1, round(1.0 / (fps * control_dt)))


def refuse_unused(args, options: tuple[str, ...], used: bool, flag: str = "--video") -> None:
  """Options of a recording given without its `flag` (``--video``, ``--video-dir``; changed
  from their defaults): an error naming them, not settings ignored unannounced."""
  import dataclasses

  if used:
    return
  defaults = {f.name: f.default for f in dataclasses.fields(args)}
  changed = [name for name in options if getattr(args, name) != defaults[name]]
  if changed:
    flags = ", ".join("--" + name.replace("_", "-") for name in changed)
    raise FastStairInputError(f"{flags} given without {flag}: they set the recording only")
