"""Could the camera have seen a track this frame? A miss is evidence of absence only if so.

A track that goes unmeasured is either a person who left, or a person the camera could not see:
outside its field of view (a turning robot looks away from a group for most of each turn), or
hidden behind someone nearer. Only the first kind of miss should end the track soon; the second
kind keeps it alive (in ``odom``, where standing people stay put while the robot turns), so that
the person gets their old id back when they are seen again.

``TrackView`` answers the question for the tracks' predicted positions: it knows where the camera
is (the robot's pose in the tracks' frame, or the origin of the robot frame), which way it looks,
its horizontal field of view (from the camera's intrinsics) and this frame's measured people.

- out of view: the predicted position's bearing from the camera lies outside the horizontal field
  of view, shrunk at each edge by the angle ``edge_margin_m`` subtends at the track's range (a
  person whose centre is that close to the edge shows too little of themselves to be detected);
- occluded: a measured person at least ``occluder_gap_m`` nearer than the track overlaps it in
  bearing: the two bearings are closer than the angles their half widths (``occluder_half_width_m``
  each) subtend at their ranges, added.

Positions are (n, 2) arrays in metres in the tracks' frame; angles radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from common.camera import CameraModel


@dataclass(frozen=True)
class TrackView:
    """The camera's position and heading in the tracks' frame and what bounds its view.

    - ``x``, ``y``, ``yaw``: the camera's floor position (m) and the direction it looks (rad) in the
      tracks' frame (the robot's pose in ``odom``, or 0, 0, 0 in the robot frame);
    - ``left_rad``, ``right_rad``: the bearings of the image's left and right edges relative to the
      optical axis (left positive; ``from_camera``: ``atan(cx / fx)`` and ``-atan((width - cx) / fx)``);
    - ``edge_margin_m``: how far inside an edge a person's centre must be to count as in view, m;
    - ``occluder_half_width_m``: half the width of a person as an occluder (shoulders), m;
    - ``occluder_gap_m``: how much nearer an occluder must be than the track, m.
    """

    x: float
    y: float
    yaw: float
    left_rad: float
    right_rad: float
    edge_margin_m: float = 0.4
    occluder_half_width_m: float = 0.3
    occluder_gap_m: float = 0.3

    @classmethod
    def from_camera(cls, camera: CameraModel, x: float = 0.0, y: float = 0.0, yaw: float = 0.0, **margins: float) -> TrackView:
        """The view of ``camera`` mounted on a robot at pose ``(x, y, yaw)`` in the tracks' frame."""
        left = math.atan2(camera.cx, camera.fx)
        right = -math.atan2(camera.width - camera.cx, camera.fx)
        return cls(x, y, yaw, left, right, **margins)

    def bearings_and_ranges(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bearing relative to the optical axis (rad, left positive, in [-pi, pi)) and floor range (m) of (n, 2) points."""
        d = np.asarray(xy, dtype=np.float64).reshape(-1, 2) - np.array([self.x, self.y])
        r = np.hypot(d[:, 0], d[:, 1])
        b = np.arctan2(d[:, 1], d[:, 0]) - self.yaw
        return (b + math.pi) % (2 * math.pi) - math.pi, r

    def in_field_of_view(self, xy: np.ndarray) -> np.ndarray:
        """(n,) bool: the points lie inside the field of view, by the edge margin."""
        b, r = self.bearings_and_ranges(xy)
        margin = np.arctan2(self.edge_margin_m, np.maximum(r, 1e-6))
        return (b <= self.left_rad - margin) & (b >= self.right_rad + margin)

    def occluded(self, xy: np.ndarray, measured_xy: np.ndarray) -> np.ndarray:
        """(n,) bool: a measured person nearer than the point by ``occluder_gap_m`` covers its bearing."""
        n = len(np.asarray(xy).reshape(-1, 2))
        m = np.asarray(measured_xy, dtype=np.float64).reshape(-1, 2)
        if n == 0 or len(m) == 0:
            return np.zeros(n, dtype=bool)
        bt, rt = self.bearings_and_ranges(xy)
        bm, rm = self.bearings_and_ranges(m)
        width = (
            np.arctan2(self.occluder_half_width_m, np.maximum(rm, 1e-6))[None, :]
            + np.arctan2(self.occluder_half_width_m, np.maximum(rt, 1e-6))[:, None]
        )
        apart = np.abs((bt[:, None] - bm[None, :] + math.pi) % (2 * math.pi) - math.pi)
        nearer = rm[None, :] <= rt[:, None] - self.occluder_gap_m
        covered: np.ndarray = (nearer & (apart <= width)).any(axis=1)
        return covered

    def could_see(self, xy: np.ndarray, measured_xy: np.ndarray) -> np.ndarray:
        """(n,) bool: in the field of view and not hidden behind a measured person."""
        return self.in_field_of_view(xy) & ~self.occluded(xy, measured_xy)
