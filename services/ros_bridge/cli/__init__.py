"""Sub-commands of ``python -m services.ros_bridge``."""
