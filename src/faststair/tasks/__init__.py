"""mjlab task configs and FastStair's own MDP terms."""
