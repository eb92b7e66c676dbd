"""``python -m services.ros_bridge [serve]``: run the ROS 2 output adapter."""

import sys

from common.cli import dispatch

COMMANDS = {
    "serve": ("services.ros_bridge.cli.serve", "publish groups as ROS 2 CDR messages under ros/<robot>/ (default)"),
}

if __name__ == "__main__":
    sys.exit(dispatch("python -m services.ros_bridge", COMMANDS, default="serve"))
