"""``truth`` backend: returns the ground-truth boxes it is given (synthetic scenes and tests)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from common.camera import CameraModel
from common.detection import Detection
from services.detector.backends.base import DetectorBackend, TruthBoxes, clip_box


class TruthDetector(DetectorBackend):
    name = "truth"

    def detect(
        self, rgb: np.ndarray | None, depth_mm: np.ndarray | None, camera: CameraModel, truth_boxes: TruthBoxes = None
    ) -> list[Detection]:
        if truth_boxes is None:
            raise ValueError("the 'truth' detector backend needs truth_boxes (from the synthetic scene's labels)")
        boxes = list(truth_boxes.values()) if isinstance(truth_boxes, Mapping) else list(truth_boxes)
        out = []
        for i, box in enumerate(boxes):
            if len(box) != 4 or not all(np.isfinite(float(v)) for v in box):
                raise ValueError(f"truth box {i} must be 4 finite numbers (x0, y0, x1, y1), got {box!r}")
            if box[2] <= box[0] or box[3] <= box[1]:
                raise ValueError(f"truth box {i} is empty or inverted: {box!r}")
            out.append(Detection(clip_box(box, camera), 1.0))
        return out
