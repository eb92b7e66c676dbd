"""Pictures of the pipeline's output: the camera frame with boxes and facing arrows, beside a
top-down view of the people and their groups (OpenCV drawing, no GUI needed).

Colours: one per group (by group index), grey for singletons. Top-down view: robot at the bottom
centre, x (forward) up, y (left) to the left, a 1 m grid, the camera's field of view as two lines.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from common.camera import CameraModel
from common.group_colours import GREY, group_colour
from common.messages.groups import Groups


def colour_of(groups: Groups) -> dict[str, tuple[int, int, int]]:
    colours = {p.id: GREY for p in groups.people}
    for g in groups.groups:
        for pid in g.members:
            colours[pid] = group_colour(g.id)
    return colours


def draw_camera(rgb: np.ndarray, groups: Groups, camera: CameraModel) -> np.ndarray:
    """The camera frame (RGB) with each person's box in its group colour and a facing arrow on the
    floor (person position -> 0.6 m ahead along theta, projected)."""
    img = np.ascontiguousarray(rgb.copy())
    colours = colour_of(groups)
    for p in groups.people:
        c = colours[p.id]
        if p.box is not None:
            x0, y0, x1, y1 = (int(round(v)) for v in p.box)
            cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), c, 2)
            cv2.putText(img, p.id, (x0 + 2, max(12, y0 + 14)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, c, 1, cv2.LINE_AA)
        if groups.frame_id == "robot":
            ends = camera.project(
                np.array([[p.x, p.y, 0.0], [p.x + 0.6 * math.cos(p.theta), p.y + 0.6 * math.sin(p.theta), 0.0]])
            )
            if np.all(np.isfinite(ends)):
                (u0, v0), (u1, v1) = ends
                cv2.arrowedLine(img, (int(u0), int(v0)), (int(u1), int(v1)), c, 2, cv2.LINE_AA, tipLength=0.3)
    return img


def draw_top_down(
    groups: Groups, size: tuple[int, int] = (480, 480), camera: CameraModel | None = None, extent_m: float | None = None
) -> np.ndarray:
    """Top-down view (RGB). In the robot frame the robot sits at the bottom centre; for other frames
    (third-person datasets) the view fits the people."""
    h, w = size
    img = np.full((h, w, 3), 255, np.uint8)
    pts = np.array([[p.x, p.y] for p in groups.people], np.float64).reshape(-1, 2)
    if groups.frame_id == "robot":
        span = extent_m or 8.0
        scale = (h - 20) / span

        def to_px(x: float, y: float) -> tuple[int, int]:
            return int(round(w / 2 - y * scale)), int(round(h - 10 - x * scale))

        for m in range(1, int(span) + 1):
            cv2.circle(img, to_px(0, 0), int(m * scale), (230, 230, 230), 1)
        if camera is not None:
            half = math.atan((camera.width / 2) / camera.fx)
            for s in (-1, 1):
                cv2.line(img, to_px(0, 0), to_px(span * math.cos(half), s * span * math.sin(half)), (200, 200, 200), 1)
        cv2.drawMarker(img, to_px(0, 0), (0, 0, 0), cv2.MARKER_TRIANGLE_UP, 14, 2)
    else:
        lo = pts.min(axis=0) - 1.0 if len(pts) else np.zeros(2)
        hi = pts.max(axis=0) + 1.0 if len(pts) else np.ones(2)
        scale = min((w - 20) / max(hi[0] - lo[0], 1e-6), (h - 20) / max(hi[1] - lo[1], 1e-6))

        def to_px(x: float, y: float) -> tuple[int, int]:
            return int(round(10 + (x - lo[0]) * scale)), int(round(h - 10 - (y - lo[1]) * scale))

    colours = colour_of(groups)
    for g in groups.groups:
        c = group_colour(g.id)
        members = [p for p in groups.people if p.id in g.members]
        radius = max(math.hypot(p.x - g.center[0], p.y - g.center[1]) for p in members) + 0.35
        cv2.circle(img, to_px(*g.center), max(3, int(radius * scale)), c, 1, cv2.LINE_AA)
    for p in groups.people:
        c = colours[p.id]
        centre = to_px(p.x, p.y)
        cv2.circle(img, centre, max(3, int(0.18 * scale)), c, -1, cv2.LINE_AA)
        cv2.arrowedLine(
            img,
            centre,
            to_px(p.x + 0.5 * math.cos(p.theta), p.y + 0.5 * math.sin(p.theta)),
            (0, 0, 0),
            1,
            cv2.LINE_AA,
            tipLength=0.3,
        )
        cv2.putText(img, p.id, (centre[0] + 6, centre[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(
        img,
        f"seq {groups.seq}  {len(groups.groups)} groups  {groups.latency_ms:.0f} ms",
        (8, 18),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        (0, 0, 0),
        1,
        cv2.LINE_AA,
    )
    return img


def compose(groups: Groups, rgb: np.ndarray | None, camera: CameraModel | None) -> np.ndarray:
    """Camera view (when there is one) beside the top-down view, as one RGB image."""
    if rgb is None or camera is None:
        return draw_top_down(groups, camera=camera)
    left = draw_camera(rgb, groups, camera)
    right = draw_top_down(groups, size=(left.shape[0], left.shape[0]), camera=camera)
    return np.concatenate([left, right], axis=1)


def write_picture(path: str, image_rgb: np.ndarray) -> None:
    """Write atomically (temp file + rename) so a viewer never sees half a file."""
    import os

    tmp = f"{path}.tmp.png"
    if not cv2.imwrite(tmp, cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {tmp}")
    os.replace(tmp, path)
