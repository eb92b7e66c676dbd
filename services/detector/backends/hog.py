"""``hog`` backend: OpenCV's HOG + linear SVM people detector (Dalal & Triggs) on RGB.

Needs ``opencv-python-headless`` < 5 (OpenCV 5 moved HOG out of the main package). HOG windows
are about 1.3x larger than the person, so boxes are shrunk by ``shrink`` of their width and height
on each side. Overlapping boxes are merged by non-maximum suppression.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from common.camera import CameraModel
from common.detection import Detection
from services.detector.backends.base import DetectorBackend, TruthBoxes, check_image, clip_box, nms


class HogDetector(DetectorBackend):
    name = "hog"

    def __init__(
        self,
        scale: float = 1.05,
        win_stride: int = 8,
        padding: int = 8,
        hit_threshold: float = 0.0,
        shrink: float = 0.1,
        nms_iou: float = 0.45,
        upscale: float = 1.0,
    ) -> None:
        if not hasattr(cv2, "HOGDescriptor"):
            raise ValueError("the hog backend needs OpenCV with HOGDescriptor (opencv-python-headless < 5)")
        if not (scale > 1.0 and win_stride >= 1 and 0 <= shrink < 0.5 and upscale > 0):
            raise ValueError(f"hog: bad parameters scale={scale}, win_stride={win_stride}, shrink={shrink}, upscale={upscale}")
        self.hog = cv2.HOGDescriptor()
        # the stub types the detector as Sequence[float]; at runtime it is already a float32 array (no copy)
        self.hog.setSVMDetector(np.asarray(cv2.HOGDescriptor.getDefaultPeopleDetector(), np.float32))
        self.scale, self.win_stride, self.padding = float(scale), int(win_stride), int(padding)
        self.hit_threshold, self.shrink, self.nms_iou, self.upscale = (
            float(hit_threshold),
            float(shrink),
            float(nms_iou),
            float(upscale),
        )

    def describe(self) -> dict[str, Any]:
        return {
            "backend": self.name,
            "model": "opencv-default-people-hog",
            "opencv": cv2.__version__,
            "scale": self.scale,
            "win_stride": self.win_stride,
            "shrink": self.shrink,
            "upscale": self.upscale,
        }

    def detect(
        self, rgb: np.ndarray | None, depth_mm: np.ndarray | None, camera: CameraModel, truth_boxes: TruthBoxes = None
    ) -> list[Detection]:
        rgb = check_image("rgb", rgb, camera, 3, np.uint8)
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if self.upscale != 1.0:
            gray = cv2.resize(gray, None, fx=self.upscale, fy=self.upscale, interpolation=cv2.INTER_LINEAR)
        rects, weights = self.hog.detectMultiScale(
            gray, hitThreshold=self.hit_threshold, winStride=(self.win_stride,) * 2, padding=(self.padding,) * 2, scale=self.scale
        )
        if len(rects) == 0:
            return []
        xywh = np.asarray(rects, np.float64) / self.upscale  # (N, 4) x, y, w, h in input-image pixels
        margins = np.asarray(weights, np.float64).reshape(-1)
        boxes = np.stack(
            [
                xywh[:, 0] + self.shrink * xywh[:, 2],
                xywh[:, 1] + self.shrink * xywh[:, 3],
                xywh[:, 0] + (1 - self.shrink) * xywh[:, 2],
                xywh[:, 1] + (1 - self.shrink) * xywh[:, 3],
            ],
            axis=1,
        )
        # SVM margins -> (0, 1) scores
        scores = 1.0 / (1.0 + np.exp(-margins))
        keep = nms(boxes, scores, self.nms_iou)
        return [Detection(clip_box(boxes[i], camera), float(scores[i])) for i in keep]
