"""Top-down placement: from a detection box and the depth image to a person on the floor plane.

``mode="metric"`` (default): a robust depth (median of the valid depth over the box core: rows
20-55 %, columns 30-70 %, i.e. the torso, clear of legs behind furniture and of the background
beside the body) back-projected through the box's core centre with the camera model, pushed
``surface_offset_m`` further along the horizontal ray (the depth sees the body's front surface,
the label is its centre), giving metric (x, y) in the robot frame. Orientation: the network's
ray-relative angle composed with the ray's bearing (``common.camera.world_from_ray_relative``).

``mode="normalised"``: the GROWL paper's RICA placement for comparison: x = box-centre column /
image width, y = depth / 8 m. The plane (x, y) is the robot frame turned by -90 deg and scaled
(column grows to the robot's right, depth grows forward), so theta there = robot theta + 90 deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from common.camera import CameraModel, bearing, world_from_ray_relative

MODES = ("metric", "normalised")
NORMALISED_DEPTH_M = 8.0


@dataclass(frozen=True)
class PlacedPerson:
    """A person on the top-down plane: (x, y) metres (or normalised units), theta radians CCW
    from +x of that plane, the robust depth used (metres) and the detection box."""

    x: float
    y: float
    theta: float
    depth_m: float | None
    box: tuple[float, float, float, float]


def robust_depth_m(depth_mm: np.ndarray, box: Sequence[float], core=((0.2, 0.55), (0.3, 0.7))) -> float | None:
    """Median valid depth (metres) over the box core; the whole box if the core has no reading;
    ``None`` if the box has none."""
    h, w = depth_mm.shape
    x0, y0, x1, y1 = (float(v) for v in box)
    (r0, r1), (c0, c1) = core
    for rows, cols in (((r0, r1), (c0, c1)), ((0.0, 1.0), (0.0, 1.0))):
        ya, yb = int(max(0, math.floor(y0 + rows[0] * (y1 - y0)))), int(min(h, math.ceil(y0 + rows[1] * (y1 - y0))))
        xa, xb = int(max(0, math.floor(x0 + cols[0] * (x1 - x0)))), int(min(w, math.ceil(x0 + cols[1] * (x1 - x0))))
        patch = depth_mm[ya:yb, xa:xb]
        valid = patch[patch > 0]
        if valid.size:
            # the nearest dense layer: drop readings > 0.6 m behind the 20th percentile (background
            # seen between arms and torso) before taking the median
            near = np.percentile(valid, 20)
            valid = valid[valid <= near + 600]
            return float(np.median(valid)) / 1000.0
    return None


def place(depth_mm: np.ndarray, detections: Sequence, camera: CameraModel, ray_relative_theta: Sequence[float] | np.ndarray,
          mode: str = "metric", surface_offset_m: float = 0.1) -> list[PlacedPerson]:
    """Place each detection (anything with ``.box``); detections without any valid depth are
    left out. ``ray_relative_theta`` holds one angle per detection (radians, NICR convention)."""
    if mode not in MODES:
        raise ValueError(f"placement mode must be one of {MODES}, got {mode!r}")
    if not isinstance(depth_mm, np.ndarray) or depth_mm.ndim != 2:
        raise ValueError("depth_mm must be a 2-D array (millimetres)")
    phis = np.asarray(ray_relative_theta, dtype=np.float64).reshape(-1)
    if len(phis) != len(detections):
        raise ValueError(f"need one orientation per detection: {len(phis)} angles for {len(detections)} detections")
    out: list[PlacedPerson] = []
    for det, phi in zip(detections, phis):
        box = tuple(float(v) for v in det.box)
        z = robust_depth_m(depth_mm, box)
        if z is None:
            continue
        u = 0.5 * (box[0] + box[2])
        v = box[1] + 0.375 * (box[3] - box[1])
        p = camera.backproject(u, v, z)[0]
        b = float(bearing(p[0], p[1]))
        x, y = p[0] + surface_offset_m * math.cos(b), p[1] + surface_offset_m * math.sin(b)
        theta = float(world_from_ray_relative(phi, b))
        if mode == "metric":
            out.append(PlacedPerson(float(x), float(y), theta, z, box))
        else:
            out.append(PlacedPerson(u / camera.width, z / NORMALISED_DEPTH_M,
                                    float(world_from_ray_relative(phi + math.pi / 2, b)), z, box))
    return out
