"""``python -m services.sources COMMAND``: feed the pipeline."""

import sys

from common.cli import dispatch

COMMANDS = {
    "demo": ("services.sources.cli.demo", "publish synthetic RGB-D frames where people form, change and leave groups"),
    "replay": ("services.sources.cli.replay", "publish a dataset from ../shared as people payloads (third-person mode)"),
    "ros-camera": ("services.sources.cli.ros_camera", "turn bridged ROS 2 RGB-D image topics (CDR on Zenoh) into camera frames"),
    "record": ("services.sources.cli.record", "record a run's camera, detections, people and groups to an MCAP file"),
    "bag": ("services.sources.cli.bag", "play the RGB-D image topics of an MCAP or rosbag2 file into the pipeline"),
}

if __name__ == "__main__":
    sys.exit(dispatch("python -m services.sources", COMMANDS, default=None))
