"""A person's height above the floor, measured from a detection box and the placed floor position.

Why: position alone cannot tell two people apart when one walks away while the camera looks
elsewhere and the other comes back near where the first one stood (a turning robot looks away
for most of each turn). Body heights differ from person to person by about a tenth of a metre
(standard deviation) and a person's measured height is steady within a few centimetres, so the
trackers use it as an appearance cue (``association.assign``): a measurement far from a track's
height is not that track's person.

The head's height is where the camera ray through the box's top row, at the box's middle column,
passes the person's floor position (robot frame): ``h = camera height + t * ray_z`` with ``t`` the
ray length that covers the floor range to the person. A box whose top touches the image's top
border has lost the head (None).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from common.camera import CameraModel


def head_height_m(camera: CameraModel, x: float, y: float, box: Sequence[float], edge_px: float = 1.0) -> float | None:
    """Height (m above the floor) of the top of ``box`` ``(x1, y1, x2, y2)`` (pixels) at the floor
    position ``(x, y)`` (m, robot frame); None when the box's top is within ``edge_px`` of the
    image's top, the ray does not go outward, or a number is not finite."""
    x1, top, x2 = float(box[0]), float(box[1]), float(box[2])
    if not all(math.isfinite(v) for v in (x, y, x1, top, x2)) or top <= edge_px:
        return None
    ray_cam = np.array([((x1 + x2) / 2 - camera.cx) / camera.fx, (top - camera.cy) / camera.fy, 1.0])
    ray = camera.rotation @ ray_cam  # direction in the robot frame
    horizontal = math.hypot(ray[0], ray[1])
    origin = camera.translation
    reach = math.hypot(x - origin[0], y - origin[1])
    if horizontal <= 1e-9 or reach <= 1e-6:
        return None
    return float(origin[2] + reach / horizontal * ray[2])
