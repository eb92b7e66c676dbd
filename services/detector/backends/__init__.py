"""Person-detector backends behind one interface, chosen by name (``make_backend``).

* ``depth`` (default for RGB-D): floor-grid blob detection from depth and the camera pose.
* ``hog``: OpenCV's HOG + linear SVM people detector on RGB, boxes shrunk to the body.
* ``onnx``: a user-supplied YOLO-family ONNX model run through ``cv2.dnn`` (decoding + NMS).
* ``truth``: passes through ground-truth boxes (synthetic scenes, tests).

Imports are lazy so that choosing ``depth`` does not load anything it does not need.
"""

from __future__ import annotations

import importlib
from typing import Any

from common.detection import Detection
from services.detector.backends.base import DetectorBackend

BACKENDS: dict[str, str] = {
    "depth": "services.detector.backends.depth:DepthBlobDetector",
    "hog": "services.detector.backends.hog:HogDetector",
    "onnx": "services.detector.backends.onnx:OnnxYoloDetector",
    "truth": "services.detector.backends.truth:TruthDetector",
}

DEFAULT_BACKEND = "depth"


def backend_names() -> list[str]:
    return sorted(BACKENDS)


def make_backend(name: str = DEFAULT_BACKEND, **options: Any) -> DetectorBackend:
    """Build a backend by name; ``ValueError`` names an unknown backend or bad option."""
    if name not in BACKENDS:
        raise ValueError(f"unknown detector backend '{name}' (known: {', '.join(backend_names())})")
    module_name, class_name = BACKENDS[name].split(":")
    cls = getattr(importlib.import_module(module_name), class_name)
    try:
        return cls(**options)
    except TypeError as exc:  # unexpected keyword
        raise ValueError(f"detector backend '{name}': {exc}") from None


__all__ = ["BACKENDS", "DEFAULT_BACKEND", "Detection", "DetectorBackend", "backend_names", "make_backend"]
