"""How the demo robot moves in the world: its pose in the ``odom`` frame over time.

Why: tracking and grouping must survive a robot that turns or drives, so the demo can move its
camera. A motion is a pure function of time (no state, no randomness), given by a short spec:

- ``none``: the robot stays at the origin facing +x (the default);
- ``turn:DEG_S``: it turns on the spot at DEG_S degrees per second (CCW when positive), round and round;
- ``sweep:DEG_S:AMPLITUDE_DEG``: it turns at DEG_S back and forth between -AMPLITUDE and +AMPLITUDE
  degrees (a robot looking around);
- ``path:X,Y,YAW_DEG;X,Y,YAW_DEG;...[@SPEED_M_S]``: it drives through the given poses at SPEED
  (default 0.3 m/s; yaw interpolated along each leg), then back, forever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RobotPose:
    """The robot in ``odom``: position (m) and yaw (rad, CCW from the odom x axis)."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


@dataclass(frozen=True)
class RobotMotion:
    """``pose_at(t)``: the robot's pose ``t`` seconds after the start."""

    kind: str = "none"
    rate_rad_s: float = 0.0
    amplitude_rad: float = 0.0
    waypoints: tuple[RobotPose, ...] = ()
    speed_m_s: float = 0.3

    @property
    def moves(self) -> bool:
        return self.kind != "none"

    def pose_at(self, t: float) -> RobotPose:
        if self.kind == "turn":
            return RobotPose(yaw=self.rate_rad_s * t)
        if self.kind == "sweep":
            return RobotPose(yaw=_triangle(self.rate_rad_s * t, self.amplitude_rad))
        if self.kind == "path":
            return self._along_path(t)
        return RobotPose()

    def _along_path(self, t: float) -> RobotPose:
        legs = list(zip(self.waypoints, self.waypoints[1:]))
        lengths = [max(math.hypot(b.x - a.x, b.y - a.y), 1e-9) for a, b in legs]
        total = sum(lengths)
        s = (self.speed_m_s * t) % (2 * total)
        if s > total:  # on the way back
            s = 2 * total - s
        for (a, b), length in zip(legs, lengths):
            if s <= length:
                f = s / length
                yaw = a.yaw + f * math.remainder(b.yaw - a.yaw, 2 * math.pi)
                return RobotPose(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), yaw)
            s -= length
        return self.waypoints[-1]


def _triangle(phase: float, amplitude: float) -> float:
    """A triangle wave of slope 1 between -amplitude and +amplitude, 0 at phase 0."""
    if amplitude <= 0:
        return 0.0
    period = 4 * amplitude
    p = (phase + amplitude) % period
    return p - amplitude if p < 2 * amplitude else 3 * amplitude - p


def parse_robot_motion(spec: str) -> RobotMotion:
    """A ``RobotMotion`` from its spec (module docstring); a bad spec is a ``ValueError`` naming it."""
    kind, _, rest = spec.strip().partition(":")
    try:
        if kind == "none" and not rest:
            return RobotMotion()
        if kind == "turn":
            return RobotMotion("turn", rate_rad_s=math.radians(float(rest)))
        if kind == "sweep":
            rate, amplitude = (float(v) for v in rest.split(":"))
            if not (rate > 0 and amplitude > 0):
                raise ValueError("rate and amplitude must be > 0")
            return RobotMotion("sweep", rate_rad_s=math.radians(rate), amplitude_rad=math.radians(amplitude))
        if kind == "path":
            poses, _, speed = rest.partition("@")
            points = []
            for item in poses.split(";"):
                x, y, yaw = (float(v) for v in item.split(","))
                points.append(RobotPose(x, y, math.radians(yaw)))
            if len(points) < 2:
                raise ValueError("a path needs at least two poses")
            motion = RobotMotion("path", waypoints=tuple(points), speed_m_s=float(speed) if speed else 0.3)
            if not motion.speed_m_s > 0:
                raise ValueError("the speed must be > 0 m/s")
            return motion
    except ValueError as exc:
        raise ValueError(f"robot motion {spec!r}: {exc} (see common/synthetic/robot_motion.py)") from None
    raise ValueError(
        f"robot motion {spec!r}: expected none, turn:DEG_S, sweep:DEG_S:AMPLITUDE_DEG or path:X,Y,YAW;X,Y,YAW[@SPEED_M_S]"
    )


__all__ = ["RobotMotion", "RobotPose", "parse_robot_motion"]
