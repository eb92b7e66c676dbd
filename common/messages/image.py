"""Image fields inside payloads: raw arrays, PNG-compressed depth or JPEG-compressed colour.

Wire form (a msgpack map)::

    {"format": "raw",  "dtype": "<u2", "shape": [480, 640], "data": <bytes>}   # any allowed dtype
    {"format": "png",  "dtype": "<u2", "shape": [480, 640], "data": <PNG file bytes>}  # lossless depth
    {"format": "jpeg", "dtype": "|u1", "shape": [480, 640, 3], "data": <JPEG file bytes>}  # RGB order

``shape`` and ``dtype`` are always present so a decoder can check what it got. JPEG is lossy and is
used only for colour; depth is never JPEG-compressed (it would corrupt distances). Colour images are
RGB in memory and on the wire (the JPEG is written from RGB, so a standard decoder yields RGB).
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from common.messages.codec import MessageError, as_int, as_list, as_map, as_str, decode_array, encode_array, field

FORMATS = ("raw", "png", "jpeg")


def encode_image(image: np.ndarray, fmt: str = "raw", jpeg_quality: int = 85) -> dict[str, Any]:
    """Encode an (H, W) uint16 depth or (H, W, 3) uint8 RGB image as ``fmt``."""
    if fmt not in FORMATS:
        raise MessageError(f"image format must be one of {FORMATS}, got {fmt!r}")
    image = np.ascontiguousarray(image)
    if fmt == "raw":
        return {"format": "raw", **encode_array(image)}
    if fmt == "png":
        if image.dtype not in (np.uint8, np.uint16) or image.ndim not in (2, 3):
            raise MessageError(f"PNG needs a uint8/uint16 image, got {image.dtype} {image.shape}")
        src = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
        ok, buf = cv2.imencode(".png", src, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    else:
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise MessageError(f"JPEG needs an (H, W, 3) uint8 RGB image, got {image.dtype} {image.shape}")
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    if not ok:
        raise MessageError(f"OpenCV could not encode the image as {fmt}")
    return {"format": fmt, "dtype": image.dtype.str, "shape": list(image.shape), "data": buf.tobytes()}


def decode_image(value: Any, where: str, dtype: str, ndim: int) -> np.ndarray:
    """Decode an image field and check it has ``dtype`` and ``ndim`` dimensions."""
    m = as_map(value, where)
    fmt = as_str(field(m, "format", where), f"{where}.format")
    if fmt not in FORMATS:
        raise MessageError(f"{where}.format: must be one of {FORMATS}, got {fmt!r}")
    if fmt == "raw":
        return decode_array(m, where, dtypes=[dtype], ndim=ndim)
    got_dtype = as_str(field(m, "dtype", where), f"{where}.dtype")
    if got_dtype != dtype:
        raise MessageError(f"{where}.dtype: expected {dtype}, got {got_dtype!r}")
    shape = [as_int(s, f"{where}.shape[{i}]", 1) for i, s in enumerate(as_list(field(m, "shape", where), f"{where}.shape"))]
    if len(shape) != ndim:
        raise MessageError(f"{where}.shape: expected {ndim} dimensions, got {shape}")
    data = field(m, "data", where)
    if not isinstance(data, (bytes, bytearray)) or len(data) == 0:
        raise MessageError(f"{where}.data: must be non-empty bytes")
    flags = cv2.IMREAD_UNCHANGED if fmt == "png" else cv2.IMREAD_COLOR
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)
    if img is None:
        raise MessageError(f"{where}: the {fmt} data could not be decoded")
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    if list(img.shape) != shape or img.dtype.str != dtype:
        raise MessageError(f"{where}: decoded {fmt} is {img.dtype.str} {list(img.shape)}, header says {dtype} {shape}")
    return img
