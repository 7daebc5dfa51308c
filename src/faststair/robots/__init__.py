"""Per-robot constants: what FastStair's task and planner need to know about a humanoid."""

from faststair.robots.registry import ROBOTS, robot_spec
from faststair.robots.spec import RobotDescription, RobotSpec

__all__ = ["ROBOTS", "RobotDescription", "RobotSpec", "robot_spec"]
