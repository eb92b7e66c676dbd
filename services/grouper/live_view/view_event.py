"""The pure step of the live view: one groups payload (and the camera image of the same seq) -> the
JSON map the page draws, one Server-Sent Event per payload.

Event map (``view_event``)::

    {"robot", "seq", "stamp_ns", "frame_id", "latency_ms" (camera capture -> groups publish, from the
     payload), "received_ns" (when this server received the payload, ns since the epoch),
     "people": [{"id", "x", "y", "theta", "box": [x0, y0, x1, y1] | null, "group": group id | null,
                 "colour": "#rrggbb", "arrow_px": [[u0, v0], [u1, v1]] | null}],
     "groups": [{"id", "members", "center": [x, y], "age_s", "confidence", "colour"}],
     "tentative": [the same maps, tracks not yet confirmed],
     "camera": {"fx", "fy", "cx", "cy", "width", "height", "height_m", "pitch_rad"} | null,
     "image": {"seq", "url"} | {"seq", "jpeg_b64"} | null}

``arrow_px`` is a person's facing arrow on the camera image (floor position -> 0.6 m ahead, projected
with the frame's camera), computed here so the page needs no camera model; it is null unless the
positions are in the robot frame and a camera image of the same seq is known. Colours are the ones
``python -m services.grouper watch`` draws (``common.group_colours``): a group keeps its colour for its
whole life, in every view.
"""

from __future__ import annotations

import base64
import math
from typing import Any

import numpy as np

from common.camera import CameraModel
from common.group_colours import GREY, group_colour
from common.messages.groups import GroupEntry, Groups
from services.grouper.live_view.camera_image import CameraImage

ARROW_M = 0.6  # facing arrow length on the floor, as the watch picture draws it
IMAGE_MODES = ("inline", "url")


def hex_colour(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _group_map(g: GroupEntry) -> dict[str, Any]:
    return {
        "id": g.id,
        "members": list(g.members),
        "center": [float(g.center[0]), float(g.center[1])],
        "age_s": float(g.age_s),
        "confidence": g.confidence,
        "colour": hex_colour(group_colour(g.id)),
    }


def _arrows(groups: Groups, camera: CameraModel) -> list[list[list[float]] | None]:
    """Each person's projected facing arrow, or None where it falls behind the camera."""
    if not groups.people:
        return []
    ends = np.array(
        [
            point
            for p in groups.people
            for point in ([p.x, p.y, 0.0], [p.x + ARROW_M * math.cos(p.theta), p.y + ARROW_M * math.sin(p.theta), 0.0])
        ]
    )
    px = camera.project(ends).reshape(-1, 2, 2)
    return [[[float(u), float(v)] for u, v in pair] if np.all(np.isfinite(pair)) else None for pair in px]


def image_ref(image: CameraImage, mode: str) -> dict[str, Any] | None:
    """How the event points at its camera image: a URL the page fetches, or the JPEG inline (base64)."""
    if image.jpeg is None:
        return None
    if mode == "url":
        return {"seq": image.seq, "url": f"/frame/{image.robot}/{image.seq}.jpg"}
    if mode == "inline":
        return {"seq": image.seq, "jpeg_b64": base64.b64encode(image.jpeg).decode("ascii")}
    raise ValueError(f"image mode must be one of {IMAGE_MODES}, got {mode!r}")


def view_event(groups: Groups, image: CameraImage | None, received_ns: int, image_mode: str = "url") -> dict[str, Any]:
    """The page's map for ``groups``; ``image`` is the camera frame of the same seq, or None (no camera
    seen, a viewer role that may not read it, or the frame already gone)."""
    member_of = {pid: g.id for g in (*groups.groups, *groups.tentative) for pid in g.members}
    colour = {g.id: hex_colour(group_colour(g.id)) for g in (*groups.groups, *groups.tentative)}
    arrows: list[list[list[float]] | None] = [None] * len(groups.people)
    camera = None
    if image is not None:
        camera = CameraModel.from_dict(image.camera)
        if groups.frame_id == "robot":
            arrows = _arrows(groups, camera)
    people = []
    for p, arrow in zip(groups.people, arrows):
        gid = member_of.get(p.id)
        people.append(
            {
                "id": p.id,
                "x": float(p.x),
                "y": float(p.y),
                "theta": float(p.theta),
                "box": None if p.box is None else [float(v) for v in p.box],
                "group": gid,
                "colour": colour[gid] if gid is not None else hex_colour(GREY),
                "arrow_px": arrow,
            }
        )
    return {
        "robot": groups.robot,
        "seq": int(groups.seq),
        "stamp_ns": int(groups.stamp_ns),
        "frame_id": groups.frame_id,
        "latency_ms": float(groups.latency_ms),
        "received_ns": int(received_ns),
        "people": people,
        "groups": [_group_map(g) for g in groups.groups],
        "tentative": [_group_map(g) for g in groups.tentative],
        "camera": None if camera is None else camera.to_dict(),
        "image": None if image is None else image_ref(image, image_mode),
    }
