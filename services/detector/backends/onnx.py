"""``onnx`` backend: a user-supplied YOLO-family ONNX person detector run through ``cv2.dnn``.

Input: the RGB frame letterboxed (aspect kept, grey padding 114) to ``input_size`` square,
scaled to [0, 1], NCHW. Output layouts decoded (``layout="auto"`` picks by shape):

* ``yolov5``: (1, N, 5 + C) rows of (cx, cy, w, h, objectness, C class scores); score =
  objectness x class score;
* ``yolov8``: (1, 4 + C, N) columns of (cx, cy, w, h, C class scores), no objectness.

Boxes are in input pixels; they are mapped back through the letterbox, filtered by
``conf_threshold`` for class ``person_class`` (COCO: 0), then non-maximum suppressed.
Nothing is downloaded: the model file is the user's.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from common.camera import CameraModel
from common.detection import Detection
from services.detector.backends.base import DetectorBackend, TruthBoxes, check_image, clip_box, nms

LAYOUTS = ("auto", "yolov5", "yolov8")


def letterbox(rgb: np.ndarray, size: int) -> tuple[np.ndarray, float, float, float]:
    """Resize keeping the aspect ratio and pad to (size, size); returns (image, gain, pad_x, pad_y)."""
    h, w = rgb.shape[:2]
    gain = min(size / h, size / w)
    nh, nw = int(round(h * gain)), int(round(w * gain))
    resized = cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_LINEAR)
    out = np.full((size, size, 3), 114, np.uint8)
    px, py = (size - nw) // 2, (size - nh) // 2
    out[py : py + nh, px : px + nw] = resized
    return out, gain, float(px), float(py)


def decode(output: np.ndarray, layout: str, person_class: int) -> tuple[np.ndarray, np.ndarray]:
    """Raw network output -> (boxes (n, 4) cx,cy,w,h in input pixels, person scores (n,))."""
    out = np.asarray(output, np.float32)
    if out.ndim == 3:
        if out.shape[0] != 1:
            raise ValueError(f"onnx detector: expected batch 1, got output shape {out.shape}")
        out = out[0]
    if out.ndim != 2:
        raise ValueError(f"onnx detector: expected a (1, N, K) or (1, K, N) output, got {output.shape}")
    if layout == "auto":
        layout = "yolov8" if out.shape[0] < out.shape[1] else "yolov5"
    if layout == "yolov8":
        out = out.T
        if out.shape[1] < 4 + person_class + 1:
            raise ValueError(f"onnx detector: yolov8 rows have {out.shape[1]} values, too few for class {person_class}")
        return out[:, :4], out[:, 4 + person_class]
    if out.shape[1] < 5 + person_class + 1:
        raise ValueError(f"onnx detector: yolov5 rows have {out.shape[1]} values, too few for class {person_class}")
    return out[:, :4], out[:, 4] * out[:, 5 + person_class]


class OnnxYoloDetector(DetectorBackend):
    name = "onnx"

    def __init__(
        self,
        model: str | None = None,
        input_size: int = 640,
        layout: str = "auto",
        person_class: int = 0,
        conf_threshold: float = 0.25,
        nms_iou: float = 0.45,
    ) -> None:
        if not model:
            raise ValueError("the onnx backend needs model=PATH to a YOLO-family .onnx file")
        path = Path(model)
        if not path.is_file():
            raise FileNotFoundError(f"onnx model not found: {path}")
        if layout not in LAYOUTS:
            raise ValueError(f"onnx layout must be one of {LAYOUTS}, got {layout!r}")
        try:
            self.net = cv2.dnn.readNetFromONNX(str(path))
        except cv2.error as exc:
            raise ValueError(f"{path}: cv2.dnn cannot read this ONNX model ({str(exc).strip().splitlines()[-1]})") from None
        self.path = path
        self.sha256 = hashlib.sha256(path.read_bytes()).hexdigest()
        self.input_size, self.layout, self.person_class = int(input_size), layout, int(person_class)
        self.conf_threshold, self.nms_iou = float(conf_threshold), float(nms_iou)

    def describe(self) -> dict[str, Any]:
        return {
            "backend": self.name,
            "model": self.path.name,
            "sha256": self.sha256,
            "input_size": self.input_size,
            "layout": self.layout,
            "person_class": self.person_class,
            "conf_threshold": self.conf_threshold,
        }

    def detect(
        self, rgb: np.ndarray | None, depth_mm: np.ndarray | None, camera: CameraModel, truth_boxes: TruthBoxes = None
    ) -> list[Detection]:
        rgb = check_image("rgb", rgb, camera, 3, np.uint8)
        img, gain, px, py = letterbox(rgb, self.input_size)
        blob = cv2.dnn.blobFromImage(img, scalefactor=1.0 / 255.0, size=(self.input_size, self.input_size), swapRB=False)
        self.net.setInput(blob)
        raw = self.net.forward()
        cxcywh, scores = decode(raw, self.layout, self.person_class)
        keep = scores >= self.conf_threshold
        cxcywh, scores = cxcywh[keep], scores[keep]
        if len(scores) == 0:
            return []
        x0 = (cxcywh[:, 0] - cxcywh[:, 2] / 2 - px) / gain
        y0 = (cxcywh[:, 1] - cxcywh[:, 3] / 2 - py) / gain
        x1 = (cxcywh[:, 0] + cxcywh[:, 2] / 2 - px) / gain
        y1 = (cxcywh[:, 1] + cxcywh[:, 3] / 2 - py) / gain
        boxes = np.stack([x0, y0, x1, y1], axis=1).astype(np.float64)
        order = nms(boxes, scores.astype(np.float64), self.nms_iou)
        return [Detection(clip_box(boxes[i], camera), float(scores[i])) for i in order]
