"""``sensor_msgs`` images and camera info <-> the arrays and camera map of ``growl.camera_frame``.

Depth: ``16UC1`` / ``mono16`` in millimetres (the Kinect and RealSense drivers' raw depth) or
``32FC1`` in metres (what depth_image_proc and many simulators publish); both become (H, W) uint16
millimetres with 0 = no reading (NaN, inf, <= 0 and beyond 65.535 m included). Colour: ``rgb8``,
``bgr8`` (and ``rgba8``/``bgra8``/``mono8``, dropped to RGB), or a ``CompressedImage`` (JPEG or
PNG), all as (H, W, 3) uint8 RGB. Rows may be padded (``step`` > width x pixel size) and big-endian.

Every size is checked against the product's image limits (``common/messages/limits.py``) *before*
the data is touched, and every refusal is a :class:`~common.ros.types.RosMessageError` naming the
field and what was wrong.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from common.messages.codec import MessageError, check_image_size
from common.messages.image import PNG_SIGNATURE, jpeg_size, png_size
from common.ros.types import RosMessageError, header, message_class

# encoding -> (numpy dtype, channels)
_LAYOUT: dict[str, tuple[str, int]] = {
    "16UC1": ("u2", 1),
    "mono16": ("u2", 1),
    "32FC1": ("f4", 1),
    "rgb8": ("u1", 3),
    "bgr8": ("u1", 3),
    "rgba8": ("u1", 4),
    "bgra8": ("u1", 4),
    "mono8": ("u1", 1),
    "8UC1": ("u1", 1),
    "8UC3": ("u1", 3),
}
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")
_TO_RGB = {"bgr8": cv2.COLOR_BGR2RGB, "bgra8": cv2.COLOR_BGRA2RGB, "rgba8": cv2.COLOR_RGBA2RGB}
COLOUR_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8", "8UC1", "8UC3")


def _checked_size(width: Any, height: Any, where: str) -> tuple[int, int]:
    w, h = int(width), int(height)
    if w < 1 or h < 1:  # an empty image would pass the upper limits and fail later, less clearly
        raise RosMessageError(f"{where}: {w}x{h} pixels, an empty image")
    try:
        check_image_size(w, h, where)
    except MessageError as exc:
        raise RosMessageError(str(exc)) from None
    return w, h


def image_to_array(msg: Any, where: str = "image") -> np.ndarray:
    """The pixels of a ``sensor_msgs/msg/Image`` as a native-endian (H, W) or (H, W, C) array (a copy)."""
    encoding = str(msg.encoding)
    if encoding not in _LAYOUT:
        raise RosMessageError(f"{where}: image encoding {encoding!r} is not supported (use one of {', '.join(_LAYOUT)})")
    w, h = _checked_size(msg.width, msg.height, where)
    kind, channels = _LAYOUT[encoding]
    dtype = np.dtype((">" if msg.is_bigendian else "<") + kind)
    row = w * channels * dtype.itemsize
    step = int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8).ravel()
    if step < row:
        raise RosMessageError(f"{where}: step {step} is shorter than a row of {w} {encoding} pixels ({row} bytes)")
    if data.size < step * (h - 1) + row:
        raise RosMessageError(f"{where}: {data.size} data bytes for a {w}x{h} {encoding} image with step {step}")
    rows = np.lib.stride_tricks.as_strided(data, shape=(h, row), strides=(step, 1)) if h else data[:0].reshape(0, row)
    # always a copy (as documented): unpadded rows would otherwise be a read-only view into the CDR buffer
    pixels = rows.copy().view(dtype).astype(dtype.newbyteorder("="), copy=False)
    return pixels.reshape((h, w) if channels == 1 else (h, w, channels))


def depth_to_mm(msg: Any, where: str = "depth") -> np.ndarray:
    """A depth ``Image`` as (H, W) uint16 millimetres, 0 = no reading."""
    if str(msg.encoding) not in DEPTH_ENCODINGS:
        raise RosMessageError(f"{where}: depth encoding {msg.encoding!r} is not a depth image (use 16UC1 in mm or 32FC1 in m)")
    pixels = image_to_array(msg, where)
    if pixels.dtype == np.uint16:
        return pixels
    # in place on one float32 buffer: about 10x faster at 640x480 than two np.where passes
    mm = pixels.astype(np.float32, copy=False) * np.float32(1000.0)
    mm += np.float32(0.5)
    with np.errstate(invalid="ignore"):  # NaN compares False: no reading
        mm[~((mm >= 1.0) & (mm < 65536.0))] = 0.0
    return mm.astype(np.uint16)


def colour_to_rgb(msg: Any, where: str = "rgb") -> np.ndarray:
    """A colour ``Image`` as (H, W, 3) uint8 RGB."""
    encoding = str(msg.encoding)
    if encoding not in COLOUR_ENCODINGS:
        raise RosMessageError(f"{where}: colour encoding {encoding!r} is not supported (use rgb8 or bgr8)")
    pixels = image_to_array(msg, where)
    # OpenCV's channel shuffles: a numpy channel reversal is a slow strided copy (ms at 640x480)
    if pixels.ndim == 2:
        return cv2.cvtColor(pixels, cv2.COLOR_GRAY2RGB)
    if encoding in _TO_RGB:
        return cv2.cvtColor(pixels, _TO_RGB[encoding])
    return pixels


def compressed_to_rgb(msg: Any, where: str = "compressed rgb") -> np.ndarray:
    """A ``sensor_msgs/msg/CompressedImage`` (JPEG or PNG) as (H, W, 3) uint8 RGB. The file's own size
    header is checked against the image limits before it is decoded."""
    data = np.asarray(msg.data, dtype=np.uint8).ravel()
    _checked_size(*_file_size(data.tobytes(), f"{where} (format {msg.format!r})"), where)
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if bgr is None:
        raise RosMessageError(f"{where}: format {msg.format!r}: the image data does not decode")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _file_size(data: bytes, where: str) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR or a JPEG's SOF marker, without decoding the image."""
    try:
        return png_size(data, where) if data[:8] == PNG_SIGNATURE else jpeg_size(data, where)
    except MessageError as exc:
        raise RosMessageError(f"{exc} (neither a PNG nor a JPEG file)" if data[:2] != b"\xff\xd8" else str(exc)) from None


def intrinsics_from_camera_info(msg: Any, where: str = "camera_info") -> dict[str, float]:
    """``fx, fy, cx, cy, width, height`` from a ``sensor_msgs/msg/CameraInfo`` (its ``k`` matrix)."""
    k = [float(v) for v in msg.k]
    if len(k) != 9 or not all(np.isfinite(k)) or k[0] <= 0 or k[4] <= 0:
        raise RosMessageError(f"{where}: k {k} has no usable focal lengths (k[0] = fx and k[4] = fy must be > 0)")
    w, h = _checked_size(msg.width, msg.height, where)
    return {"fx": k[0], "fy": k[4], "cx": k[2], "cy": k[5], "width": float(w), "height": float(h)}


# -- the other way: product frames as ROS messages (recordings, bridges) -------------------------------
def array_to_image(pixels: np.ndarray, encoding: str, stamp_ns: int, frame_id: str) -> Any:
    """A ``sensor_msgs/msg/Image`` of (H, W) uint16 (``16UC1``), (H, W) float32 (``32FC1``) or
    (H, W, 3) uint8 (``rgb8``/``bgr8``) pixels, little-endian, unpadded."""
    kind, channels = _LAYOUT[encoding]
    want = np.dtype("<" + kind)
    if pixels.dtype.newbyteorder("<") != want or pixels.ndim != (2 if channels == 1 else 3):
        got = f"{pixels.dtype} {pixels.shape}"
        raise RosMessageError(f"{encoding} image needs {want} pixels with {channels} channel(s), got {got}")
    h, w = pixels.shape[:2]
    data = np.ascontiguousarray(pixels, dtype=want).view(np.uint8).ravel()
    return message_class("sensor_msgs/msg/Image")(
        header=header(stamp_ns, frame_id),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=w * channels * want.itemsize,
        data=data,
    )


def rgb_to_compressed(rgb: np.ndarray, stamp_ns: int, frame_id: str, jpeg_quality: int = 85) -> Any:
    """A JPEG ``sensor_msgs/msg/CompressedImage`` of (H, W, 3) uint8 RGB."""
    ok, jpeg = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    if not ok:
        raise RosMessageError(f"could not JPEG-encode a {rgb.shape} image")
    return jpeg_to_compressed(jpeg.tobytes(), stamp_ns, frame_id)


def jpeg_to_compressed(jpeg: bytes, stamp_ns: int, frame_id: str) -> Any:
    """A ``sensor_msgs/msg/CompressedImage`` holding JPEG file bytes as they are (no re-encoding)."""
    return message_class("sensor_msgs/msg/CompressedImage")(
        header=header(stamp_ns, frame_id), format="jpeg", data=np.frombuffer(jpeg, dtype=np.uint8)
    )


def camera_info(camera: dict[str, float], stamp_ns: int, frame_id: str) -> Any:
    """A ``sensor_msgs/msg/CameraInfo`` of a pinhole camera without distortion, from the camera map."""
    fx, fy, cx, cy = (float(camera[k]) for k in ("fx", "fy", "cx", "cy"))
    zero = np.zeros(0, dtype=np.float64)
    roi = message_class("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return message_class("sensor_msgs/msg/CameraInfo")(
        header=header(stamp_ns, frame_id),
        height=int(camera["height"]),
        width=int(camera["width"]),
        distortion_model="plumb_bob",
        d=zero,
        k=np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1], dtype=np.float64),
        r=np.eye(3, dtype=np.float64).ravel(),
        p=np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], dtype=np.float64),
        binning_x=0,
        binning_y=0,
        roi=roi,
    )
