"""Sources that feed the pipeline: the synthetic demo camera (RGB-D frames, robot-centric mode), the
ROS 2 camera input (a robot's bridged RGB-D topics as camera frames) and the dataset replay tool
(``people`` payloads, third-person mode)."""
