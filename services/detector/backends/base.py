"""The detector interface: ``DetectorBackend.detect(rgb, depth_mm, camera, truth_boxes=None)``."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from common.camera import CameraModel

BoxXYXY = tuple[float, float, float, float]


@dataclass(frozen=True)
class Detection:
    """One detected person.

    Args:
        box: (x0, y0, x1, y1) in pixels of the full frame, x1/y1 exclusive edges.
        score: confidence in [0, 1] (backend-specific meaning; higher = surer).
        position: floor position (x, y) in the robot frame, metres, where the backend measures it
            (``depth``), else ``None``.
    """

    box: BoxXYXY
    score: float
    position: tuple[float, float] | None = None


TruthBoxes = Mapping[str, Sequence[float]] | Sequence[Sequence[float]] | None


class DetectorBackend(ABC):
    """A person detector. Subclasses set ``name`` and implement ``detect``."""

    name: str = "base"

    @abstractmethod
    def detect(self, rgb: np.ndarray | None, depth_mm: np.ndarray | None, camera: CameraModel,
               truth_boxes: TruthBoxes = None) -> list[Detection]:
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


def box_iou(a: Sequence[float], b: Sequence[float]) -> float:
    """Intersection over union of two (x0, y0, x1, y1) boxes."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def nms(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float) -> list[int]:
    """Greedy non-maximum suppression; boxes (n, 4) xyxy, returns kept indices by score."""
    order = list(np.argsort(-scores, kind="stable"))
    keep: list[int] = []
    while order:
        i = order.pop(0)
        keep.append(int(i))
        order = [j for j in order if box_iou(boxes[i], boxes[j]) <= iou_threshold]
    return keep
