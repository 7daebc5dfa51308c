"""Perception (paper Sec. III-C): depth camera to the planner's elevation map. Plain torch."""

from faststair.perception.camera import DepthCameraCfg, backproject, corrupt_depth, pixel_rays
from faststair.perception.fusion import DepthMapFusion

__all__ = ["DepthCameraCfg", "DepthMapFusion", "backproject", "corrupt_depth", "pixel_rays"]
