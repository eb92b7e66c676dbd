"""Sources that feed the pipeline: the synthetic demo camera (RGB-D frames, robot-centric mode) and
the dataset replay tool (``people`` payloads, third-person mode)."""
