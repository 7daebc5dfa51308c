"""FastStair: planner-guided multi-stage RL for fast humanoid stair running (on mjlab)."""

__version__ = "0.1.0"
