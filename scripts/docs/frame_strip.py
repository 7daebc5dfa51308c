"""Write a strip of frames from an MP4 side by side into one PNG (docs/sim2sim_frames.png).

    faststair sim2sim --policy POLICY.onnx --scene tower --duration 2 --video tower.mp4
    python scripts/docs/frame_strip.py tower.mp4 docs/sim2sim_frames.png --times 0 0.5 1 1.2 1.36

Each frame is halved (640 x 480 -> 320 x 240) so that five fit a README's width in < 500 KB.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from faststair.utils.video import read_mp4


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument("video", type=Path)
  parser.add_argument("out", type=Path)
  parser.add_argument("--times", type=float, nargs="+", default=[0.0, 0.5, 1.0, 1.5])
  parser.add_argument("--scale", type=int, default=2, help="keep every SCALE-th pixel")
  args = parser.parse_args()
  frames, fps = read_mp4(args.video)
  picks = [min(len(frames) - 1, round(t * fps)) for t in args.times]
  strip = np.concatenate([frames[i][:: args.scale, :: args.scale] for i in picks], axis=1)
  imageio.imwrite(args.out, strip)
  print(f"wrote {args.out}: frames {picks} of {len(frames)} at {fps:g} fps, {strip.shape[1]} px")


if __name__ == "__main__":
  main()
