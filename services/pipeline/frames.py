"""Synthetic scenes as the camera frames a source publishes, so the offline chain reads them the way
the services read the camera key (with the truth boxes the ``truth`` detector backend passes on)."""

from __future__ import annotations

from common.messages.camera_frame import CameraFrame, FrameTruth
from common.synthetic import SyntheticFrame


def camera_frame_of(scene: SyntheticFrame, seq: int, robot: str = "offline", source: str = "synthetic") -> CameraFrame:
    """``scene`` as a ``CameraFrame`` with sequence number ``seq`` and the scene's ground truth
    (boxes of the visible people, their groups and floor poses); ``stamp_ns`` is ``seq``."""
    people: tuple[dict[str, float | str], ...] = tuple(
        {"id": a.id, "x": float(a.x), "y": float(a.y), "theta": float(a.theta)} for a in scene.visible_actors
    )
    boxes = {k: (float(b[0]), float(b[1]), float(b[2]), float(b[3])) for k, b in scene.boxes.items()}
    truth = FrameTruth(boxes=boxes, groups=tuple(tuple(g) for g in scene.groups), people=people)
    return CameraFrame(
        robot=robot,
        seq=seq,
        stamp_ns=seq,
        camera=scene.camera.to_dict(),
        depth_mm=scene.depth_mm,
        rgb=scene.rgb,
        source=source,
        truth=truth,
    )
