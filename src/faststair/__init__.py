"""FastStair: planner-guided multi-stage RL for fast humanoid stair running (on mjlab)."""

import os
import sys

# Offscreen rendering (every --video) through EGL unless MUJOCO_GL says otherwise, as mjlab
# sets it: mujoco reads MUJOCO_GL once, at its import, and sim2sim imports mujoco before mjlab
# (without it, mujoco would pick GLFW, which needs a display). Linux only, as in mjlab: mujoco
# refuses "egl" elsewhere.
if sys.platform.startswith("linux"):
  os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
