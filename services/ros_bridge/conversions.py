"""Where the groups-to-ROS conversion was first published; it lives in ``common/ros/group_messages.py``
now (shared by this adapter and the recordings, and no service imports another). Import from there."""

from common.ros.group_messages import TOPIC_TYPES, RosSample, ros_samples

__all__ = ["TOPIC_TYPES", "RosSample", "ros_samples"]
