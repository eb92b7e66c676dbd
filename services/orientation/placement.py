"""Top-down placement: from a detection box and the depth image to a person on the floor plane.

``mode="metric"`` (default): a robust depth (the dominant depth layer of the valid readings in the
box core: rows 20-55 %, columns 30-70 %, i.e. the torso, clear of legs behind furniture; the
median near that layer's mode, so background beside the body drops out; overlapping boxes share
out the layers, so a half-hidden person does not take its occluder's depth: ``assign_depths``)
back-projected through the box's core centre with the camera model, pushed
``surface_offset_m`` further along the horizontal ray (the depth sees the body's front surface,
the label is its centre), giving metric (x, y) in the robot frame. Orientation: the network's
ray-relative angle composed with the ray's bearing (``common.camera.world_from_ray_relative``).

``mode="normalised"``: the GROWL paper's RICA placement for comparison: x = box-centre column /
image width, y = depth / 8 m. The plane (x, y) is the robot frame turned by -90 deg and scaled
(column grows to the robot's right, depth grows forward), so theta there = robot theta + 90 deg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from common.camera import CameraModel, bearing, world_from_ray_relative
from common.detection import BoxXYXY, Detection

MODES = ("metric", "normalised")
NORMALISED_DEPTH_M = 8.0


@dataclass(frozen=True)
class PlacedPerson:
    """A person on the top-down plane: (x, y) metres (or normalised units), theta radians CCW
    from +x of that plane, the robust depth used (metres) and the detection it was placed from,
    unchanged (so its box and score reach the ``growl.people`` message as the detector gave them)."""

    x: float
    y: float
    theta: float
    depth_m: float | None
    detection: Detection

    @property
    def box(self) -> BoxXYXY:
        return self.detection.box

    @property
    def score(self) -> float:
        return self.detection.score


def _core_readings(
    depth_mm: np.ndarray, box: Sequence[float], core=((0.2, 0.55), (0.3, 0.7)), camera: CameraModel | None = None
) -> np.ndarray:
    """Valid depth readings (mm) of the box core; of the whole box if the core has none. With a
    camera, readings on the floor (below 0.3 m) or above any head (2.3 m) are dropped."""
    h, w = depth_mm.shape
    x0, y0, x1, y1 = (float(v) for v in box)
    (r0, r1), (c0, c1) = core
    for rows, cols in (((r0, r1), (c0, c1)), ((0.0, 1.0), (0.0, 1.0))):
        ya, yb = int(max(0, math.floor(y0 + rows[0] * (y1 - y0)))), int(min(h, math.ceil(y0 + rows[1] * (y1 - y0))))
        xa, xb = int(max(0, math.floor(x0 + cols[0] * (x1 - x0)))), int(min(w, math.ceil(x0 + cols[1] * (x1 - x0))))
        patch = depth_mm[ya:yb, xa:xb]
        ok = patch > 0
        if camera is not None and ok.any():
            vv, uu = np.nonzero(ok)
            height = camera.backproject(uu + xa, vv + ya, patch[ok] / 1000.0)[:, 2]
            keep = np.zeros_like(ok)
            keep[vv, uu] = (height > 0.3) & (height < 2.3)
            ok = keep
        valid = patch[ok]
        if valid.size:
            return valid.astype(np.float64)
    return np.zeros(0)


def depth_layers(readings_mm: np.ndarray, bin_mm: float = 250.0, min_share: float = 0.1) -> list[float]:
    """Depth layers (metres) among the readings, most populated first: the peaks of a 0.25 m
    histogram holding at least ``min_share`` of the readings, each refined to the median of the
    readings within 0.3 m of it."""
    if readings_mm.size == 0:
        return []
    counts, edges = np.histogram(readings_mm, bins=np.arange(readings_mm.min(), readings_mm.max() + bin_mm + 1, bin_mm))
    padded = np.concatenate([[-1], counts, [-1]])
    peaks = [
        k
        for k in range(len(counts))
        if counts[k] >= padded[k] and counts[k] > padded[k + 2] and counts[k] >= min_share * readings_mm.size
    ]
    if not peaks:
        peaks = [int(np.argmax(counts))]
    layers = []
    for k in sorted(peaks, key=lambda k: -counts[k]):
        centre = float(np.median(readings_mm[(readings_mm >= edges[k]) & (readings_mm < edges[k + 1])]))
        layers.append(float(np.median(readings_mm[np.abs(readings_mm - centre) <= 300.0])) / 1000.0)
    return layers


def robust_depth_m(depth_mm: np.ndarray, box: Sequence[float]) -> float | None:
    """The dominant depth layer (metres) of the box core (background beside the torso and small
    occluders drop out); ``None`` if the box has no valid reading."""
    layers = depth_layers(_core_readings(depth_mm, box))
    return layers[0] if layers else None


def _overlap(a: Sequence[float], b: Sequence[float]) -> bool:
    return min(a[2], b[2]) > max(a[0], b[0]) and min(a[3], b[3]) > max(a[1], b[1])


def assign_depths(
    depth_mm: np.ndarray, boxes: Sequence[Sequence[float]], camera: CameraModel | None = None
) -> list[float | None]:
    """One depth per box, resolving occlusions jointly: boxes are taken tallest first (nearest,
    usually); each takes its most populated layer that no overlapping, already placed box has
    claimed (within 0.35 m), looking over the whole box if the core is all occluder, or its
    dominant layer if every layer is claimed. A person half hidden behind
    another thus gets its own depth, not the occluder's."""
    layers = [depth_layers(_core_readings(depth_mm, b, camera=camera)) for b in boxes]
    chosen: list[float | None] = [None] * len(boxes)
    for i in sorted(range(len(boxes)), key=lambda i: -(boxes[i][3] - boxes[i][1])):
        if not layers[i]:
            continue
        claimed = [c for j, c in enumerate(chosen) if c is not None and _overlap(boxes[i], boxes[j])]
        free = [z for z in layers[i] if all(abs(z - c) > 0.35 for c in claimed)]
        if not free and claimed:  # the core is all occluder: what the whole box shows beyond it
            whole = _core_readings(depth_mm, boxes[i], core=((0.0, 1.0), (0.0, 1.0)), camera=camera)
            rest = whole[np.all(np.abs(whole[:, None] / 1000.0 - np.array(claimed)[None, :]) > 0.35, axis=1)]
            if rest.size >= 0.05 * max(1, whole.size):
                free = depth_layers(rest)
        chosen[i] = free[0] if free else layers[i][0]
    return chosen


def place(
    depth_mm: np.ndarray,
    detections: Sequence[Detection],
    camera: CameraModel,
    ray_relative_theta: Sequence[float] | np.ndarray,
    mode: str = "metric",
    surface_offset_m: float = 0.1,
) -> list[PlacedPerson]:
    """Place each detection; detections without any valid depth are left out, the others keep
    their order. ``ray_relative_theta`` holds one angle per detection (radians, NICR convention)."""
    if mode not in MODES:
        raise ValueError(f"placement mode must be one of {MODES}, got {mode!r}")
    if not isinstance(depth_mm, np.ndarray) or depth_mm.ndim != 2:
        raise ValueError("depth_mm must be a 2-D array (millimetres)")
    phis = np.asarray(ray_relative_theta, dtype=np.float64).reshape(-1)
    if len(phis) != len(detections):
        raise ValueError(f"need one orientation per detection: {len(phis)} angles for {len(detections)} detections")
    out: list[PlacedPerson] = []
    for i, det in enumerate(detections):
        if not isinstance(det, Detection):
            raise ValueError(f"detection {i} must be a common.detection.Detection, got {type(det).__name__}")
    boxes = [det.box for det in detections]
    depths = assign_depths(depth_mm, boxes, camera)
    for det, box, z, phi in zip(detections, boxes, depths, phis):
        if z is None:
            continue
        u = 0.5 * (box[0] + box[2])
        v = box[1] + 0.375 * (box[3] - box[1])
        p = camera.backproject(u, v, z)[0]
        b = float(bearing(p[0], p[1]))
        x, y = p[0] + surface_offset_m * math.cos(b), p[1] + surface_offset_m * math.sin(b)
        theta = float(world_from_ray_relative(phi, b))
        if mode == "metric":
            out.append(PlacedPerson(float(x), float(y), theta, z, det))
        else:
            out.append(
                PlacedPerson(
                    u / camera.width, z / NORMALISED_DEPTH_M, float(world_from_ray_relative(phi + math.pi / 2, b)), z, det
                )
            )
    return out
