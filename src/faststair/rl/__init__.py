"""rsl_rl side: PPO configs per stage, the runner with atomic checkpoints, training."""
