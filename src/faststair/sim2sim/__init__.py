"""Sim-to-sim: an exported ONNX policy on the task itself, the CPU engine's one-env case."""
