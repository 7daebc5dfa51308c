"""The CPU engine: mjlab's env with its physics on MuJoCo C, N simulations batched by mjbatch."""

from faststair.engines.mujoco_c.env import MujocoCRlEnv
from faststair.engines.mujoco_c.simulation import MujocoCSimulation
from faststair.engines.mujoco_c.terrain_rays import StaticTerrainCaster

__all__ = ["MujocoCRlEnv", "MujocoCSimulation", "StaticTerrainCaster"]
