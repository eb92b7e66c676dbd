"""The detector service's pure step: one RGB-D frame in, person detections out."""

from __future__ import annotations

import numpy as np

from common.camera import CameraModel
from common.detection import Detection
from services.detector.backends.base import DetectorBackend, TruthBoxes


def detect_people(
    backend: DetectorBackend,
    rgb: np.ndarray | None,
    depth_mm: np.ndarray | None,
    camera: CameraModel,
    truth_boxes: TruthBoxes = None,
) -> list[Detection]:
    """Run ``backend`` on one frame; detections sorted by score (best first), boxes clipped to
    the image and non-empty. Bad input raises ``ValueError`` naming what is wrong."""
    if not isinstance(camera, CameraModel):
        raise ValueError(f"camera must be a CameraModel, got {type(camera).__name__}")
    detections = backend.detect(rgb, depth_mm, camera, truth_boxes=truth_boxes)
    kept = [d for d in detections if not d.is_empty]
    return sorted(kept, key=lambda d: -d.score)
