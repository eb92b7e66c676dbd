"""People measured from a moving robot, placed in the robot's ``odom`` frame.

Tracks live in a frame fixed to the world so that a robot that turns or drives does not move every
person it sees: a person standing still in the room stays still in ``odom`` while the robot turns
under them. The robot's pose in ``odom`` (x, y, yaw), from its odometry, turns a robot-frame
position p into ``R(yaw) p + (x, y)`` and a facing theta into ``theta + yaw``.

Odometry can jump (a relocalisation, a reset of the odometry node); ``pose_jump_reason`` tells a
caller when consecutive poses imply a motion no robot makes, so that it resets its tracks instead
of letting every person seem to leap.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from common.angles import wrap_angle
from services.orientation.tracking.measurement import MeasuredPerson


@dataclass(frozen=True)
class Pose2D:
    """The robot's pose in ``odom``: position (m) and yaw (rad CCW from odom's +x)."""

    x: float
    y: float
    yaw: float

    def is_finite(self) -> bool:
        return all(isinstance(v, numbers.Real) and math.isfinite(float(v)) for v in (self.x, self.y, self.yaw))


@dataclass(frozen=True)
class PoseJumpLimits:
    """The fastest motion between two poses that is still believed (defaults well above a service robot's).

    - ``max_linear_speed_mps``: translation per second, m/s.
    - ``max_yaw_rate_rad_s``: rotation per second, rad/s (default 180 deg/s).
    """

    max_linear_speed_mps: float = 2.5
    max_yaw_rate_rad_s: float = math.pi


def robot_to_odom_points(pose: Pose2D, xy: np.ndarray) -> np.ndarray:
    """Robot-frame positions (n, 2), m, in ``odom``."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return np.stack([c * xy[:, 0] - s * xy[:, 1] + pose.x, s * xy[:, 0] + c * xy[:, 1] + pose.y], axis=1)


def odom_to_robot_points(pose: Pose2D, xy: np.ndarray) -> np.ndarray:
    """``odom`` positions (n, 2), m, in the robot frame at ``pose`` (the inverse of ``robot_to_odom_points``)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    d = np.asarray(xy, dtype=np.float64).reshape(-1, 2) - np.array([pose.x, pose.y])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def robot_to_odom_angle(pose: Pose2D, theta: float) -> float:
    """A robot-frame facing (rad) in ``odom``, wrapped into [-pi, pi)."""
    return float(wrap_angle(theta + pose.yaw))


def people_to_odom(pose: Pose2D, people: Sequence[MeasuredPerson]) -> list[MeasuredPerson]:
    """Robot-frame measured people in ``odom`` (confidence and external id unchanged).

    A non-finite coordinate stays non-finite, so the tracker's screening still names it.
    """
    if not people:
        return []
    xy = robot_to_odom_points(pose, np.array([[p.x, p.y] for p in people], dtype=np.float64))
    return [replace(p, x=float(q[0]), y=float(q[1]), theta=float(wrap_angle(p.theta + pose.yaw))) for p, q in zip(people, xy)]


def pose_jump_reason(
    previous: Pose2D, previous_stamp_ns: int, pose: Pose2D, stamp_ns: int, limits: PoseJumpLimits = PoseJumpLimits()
) -> str | None:
    """Why the move from ``previous`` to ``pose`` cannot be odometry, or None when it can."""
    if not pose.is_finite():
        return f"robot pose {pose} at {stamp_ns} is not finite"
    dt = (stamp_ns - previous_stamp_ns) / 1e9
    if dt <= 0:
        return None  # the frame clock judges stamps; a pose check needs a positive interval
    distance = math.hypot(pose.x - previous.x, pose.y - previous.y)
    turn = abs(float(wrap_angle(pose.yaw - previous.yaw)))
    if distance > limits.max_linear_speed_mps * dt:
        return (
            f"robot pose jumped {distance:.2f} m in {dt:.3f} s at {stamp_ns} "
            f"(more than max_linear_speed_mps={limits.max_linear_speed_mps:g})"
        )
    if turn > limits.max_yaw_rate_rad_s * dt:
        return (
            f"robot pose turned {math.degrees(turn):.1f} deg in {dt:.3f} s at {stamp_ns} "
            f"(more than max_yaw_rate_rad_s={limits.max_yaw_rate_rad_s:g})"
        )
    return None
