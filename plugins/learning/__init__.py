"""The STEP model (dual-stream map encoder on Qwen2.5-VL), its checkpoints and training inputs."""
