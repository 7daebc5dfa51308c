"""Terrain: synthetic elevation maps now; mjlab sub-terrains and evaluation scenes later."""

from faststair.terrain.heightmaps import rough_heights, stair_heights

__all__ = ["rough_heights", "stair_heights"]
