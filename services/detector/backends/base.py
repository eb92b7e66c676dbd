"""The detector interface: ``DetectorBackend.detect(rgb, depth_mm, camera, truth_boxes=None)`` returns
``common.detection.Detection``s (the one detection type every service shares)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from common.camera import CameraModel
from common.detection import BoxXYXY, Detection, box_iou

TruthBoxes = Mapping[str, Sequence[float]] | Sequence[Sequence[float]] | None


class DetectorBackend(ABC):
    """A person detector. Subclasses set ``name`` and implement ``detect``."""

    name: str = "base"

    @abstractmethod
    def detect(
        self, rgb: np.ndarray | None, depth_mm: np.ndarray | None, camera: CameraModel, truth_boxes: TruthBoxes = None
    ) -> list[Detection]:
        """People in one frame: ``rgb`` (H, W, 3) uint8 and/or ``depth_mm`` (H, W) uint16."""

    def describe(self) -> dict[str, Any]:
        """Identity and settings of the backend (goes into messages and result files)."""
        return {"backend": self.name}


def check_image(name: str, image: np.ndarray | None, camera: CameraModel, channels: int | None, dtype) -> np.ndarray:
    """Validate an input image's type and shape against the camera; ``ValueError`` says what is wrong."""
    if image is None:
        raise ValueError(f"{name} image is required by this backend")
    if not isinstance(image, np.ndarray):
        raise ValueError(f"{name} image must be a numpy array, got {type(image).__name__}")
    if image.dtype != dtype:
        raise ValueError(f"{name} image must be {np.dtype(dtype).name}, got {image.dtype}")
    want = (camera.height, camera.width) + ((channels,) if channels else ())
    if image.shape != want:
        raise ValueError(f"{name} image shape {image.shape} does not match the camera ({want})")
    return image


def clip_box(box: Sequence[float], camera: CameraModel) -> BoxXYXY:
    x0, y0, x1, y1 = (float(v) for v in box)
    return (max(0.0, x0), max(0.0, y0), min(float(camera.width), x1), min(float(camera.height), y1))


def nms(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float) -> list[int]:
    """Greedy non-maximum suppression; boxes (n, 4) xyxy, returns kept indices by score."""
    order = list(np.argsort(-scores, kind="stable"))
    keep: list[int] = []
    while order:
        i = order.pop(0)
        keep.append(int(i))
        order = [j for j in order if box_iou(boxes[i], boxes[j]) <= iou_threshold]
    return keep
