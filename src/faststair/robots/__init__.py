"""Per-robot constants: what FastStair's task and planner need to know about a humanoid."""

from faststair.robots.spec import RobotDescription, RobotSpec, robot_spec

__all__ = ["RobotDescription", "RobotSpec", "robot_spec"]
