"""Floor-plane geometry as ``geometry_msgs``: points on the floor and yaw quaternions."""

from __future__ import annotations

import math
from typing import Any

from common.ros.types import message_class


def yaw_quaternion(theta: float) -> Any:
    """``geometry_msgs/Quaternion`` of a rotation by ``theta`` radians about +z (CCW from +x)."""
    half = 0.5 * float(theta)
    return message_class("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def point(x: float, y: float, z: float = 0.0) -> Any:
    """``geometry_msgs/Point`` (z = 0 is the floor)."""
    return message_class("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=float(z))


def pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> Any:
    """``geometry_msgs/Pose`` at (x, y, z) facing ``theta``."""
    return message_class("geometry_msgs/msg/Pose")(position=point(x, y, z), orientation=yaw_quaternion(theta))
