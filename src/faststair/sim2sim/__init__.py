"""Sim-to-sim and deployment: plain MuJoCo (CPU) + ONNX Runtime, ray-cast elevation map."""
