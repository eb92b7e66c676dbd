"""Image fields inside payloads: raw arrays, PNG-compressed depth or JPEG-compressed colour.

Wire form (a msgpack map)::

    {"format": "raw",  "dtype": "<u2", "shape": [480, 640], "data": <bytes>}   # any allowed dtype
    {"format": "png",  "dtype": "<u2", "shape": [480, 640], "data": <PNG file bytes>}  # lossless depth
    {"format": "jpeg", "dtype": "|u1", "shape": [480, 640, 3], "data": <JPEG file bytes>}  # RGB order

``shape`` and ``dtype`` are always present so a decoder can check what it got. The declared shape
is held to the image limits of ``limits.py``, and a PNG's or JPEG's own width and height (read from
its IHDR or SOF header, a few bytes) must equal it *before* the file is decoded: a 140 KB PNG can
say 8000x8000 and inflate to 128 MB. JPEG is lossy and is
used only for colour; depth is never JPEG-compressed (it would corrupt distances). Colour images are
RGB in memory and on the wire (the JPEG is written from RGB, so a standard decoder yields RGB).
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from common.messages.codec import (
    MessageError,
    as_int,
    as_list,
    as_map,
    as_str,
    check_image_size,
    decode_array,
    encode_array,
    field,
)
from common.messages.limits import LIMITS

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
    shape = [
        as_int(s, f"{where}.shape[{i}]", 1, LIMITS.image_side_px)
        for i, s in enumerate(as_list(field(m, "shape", where), f"{where}.shape", 3))
    ]
    if len(shape) != ndim:
        raise MessageError(f"{where}.shape: expected {ndim} dimensions, got {shape}")
    if ndim == 3 and shape[2] != 3:
        raise MessageError(f"{where}.shape: a colour image has 3 channels, got {shape}")
    check_image_size(shape[1], shape[0], f"{where}.shape")
    if fmt == "raw":
        return decode_array(m, where, dtypes=[dtype], ndim=ndim)
    got_dtype = as_str(field(m, "dtype", where), f"{where}.dtype")
    if got_dtype != dtype:
        raise MessageError(f"{where}.dtype: expected {dtype}, got {got_dtype!r}")
    data = field(m, "data", where)
    if not isinstance(data, (bytes, bytearray)) or len(data) == 0:
        raise MessageError(f"{where}.data: must be non-empty bytes")
    width, height = png_size(data, where) if fmt == "png" else jpeg_size(data, where)
    if (height, width) != (shape[0], shape[1]):
        raise MessageError(f"{where}: the {fmt} header says {width}x{height}, the shape {shape}")
    flags = cv2.IMREAD_UNCHANGED if fmt == "png" else cv2.IMREAD_COLOR
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)
    if img is None:
        raise MessageError(f"{where}: the {fmt} data could not be decoded")
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    if list(img.shape) != shape or img.dtype.str != dtype:
        raise MessageError(f"{where}: decoded {fmt} is {img.dtype.str} {list(img.shape)}, header says {dtype} {shape}")
    return img


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(data: bytes | bytearray, where: str) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk, which the format requires first (bytes 8-24)."""
    if len(data) < 24 or data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        raise MessageError(f"{where}.data: could not be decoded: not a PNG file (no signature and IHDR header)")
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


# JPEG start-of-frame markers (C0-CF except DHT C4, JPG C8 and DAC CC) carry the image size
_SOF_MARKERS = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


def jpeg_size(data: bytes | bytearray, where: str) -> tuple[int, int]:
    """(width, height) from a JPEG's start-of-frame segment, found by walking the segments before
    it (each names its length, so this reads a few bytes per segment, never the compressed data)."""
    n = len(data)
    if n < 4 or data[0] != 0xFF or data[1] != 0xD8:
        raise MessageError(f"{where}.data: could not be decoded: not a JPEG file (no SOI marker)")
    pos = 2
    while pos + 4 <= n:
        if data[pos] != 0xFF:
            raise MessageError(f"{where}.data: could not be decoded: corrupt JPEG (no marker at byte {pos})")
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte before a marker
            pos += 1
            continue
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # markers without a length
            pos += 2
            continue
        if marker in (0xD9, 0xDA):  # end of image or start of scan before any frame header
            break
        length = int.from_bytes(data[pos + 2 : pos + 4], "big")
        if length < 2:
            raise MessageError(f"{where}.data: could not be decoded: corrupt JPEG (segment length {length} at byte {pos})")
        if marker in _SOF_MARKERS:
            if pos + 9 > n:
                break
            height = int.from_bytes(data[pos + 5 : pos + 7], "big")
            width = int.from_bytes(data[pos + 7 : pos + 9], "big")
            return width, height
        pos += 2 + length
    raise MessageError(f"{where}.data: could not be decoded: JPEG without a frame header (SOF) before its image data")
