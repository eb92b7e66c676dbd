"""The orientation service's pure step: depth frame + detections in, people on the floor out."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.camera import CameraModel
from common.detection import Detection
from services.orientation.placement import PlacedPerson, place


def orient_and_place(
    depth_mm: np.ndarray, detections: Sequence[Detection], camera: CameraModel, model, mode: str = "metric"
) -> list[PlacedPerson]:
    """Estimate each detection's ray-relative orientation from its depth crop (``model``:
    an ``OrientationModel``) and place it (``placement.place``); each placed person holds its
    detection unchanged."""
    if not isinstance(depth_mm, np.ndarray) or depth_mm.shape != (camera.height, camera.width):
        shape = getattr(depth_mm, "shape", None)
        raise ValueError(f"depth image shape {shape} does not match the camera ({camera.height}, {camera.width})")
    if depth_mm.dtype != np.uint16:
        raise ValueError(f"depth image must be uint16 millimetres, got {depth_mm.dtype}")
    if not detections:
        return []
    phis = model.predict(depth_mm, [d.box for d in detections])
    return place(depth_mm, detections, camera, phis, mode=mode)
