"""A camera frame's colour image as JPEG bytes, and its intrinsics, for the browser.

The page needs the colour image only, and a browser decodes JPEG itself, so a ``growl.camera_frame``
payload whose ``rgb`` is already JPEG (the demo's and most cameras' default) is never decoded here: its
bytes are kept as they are, after the same header checks the full decoder makes (its shape against the
camera, the JPEG's own size against the shape). The depth image is not touched at all. A ``raw`` or
``png`` colour image is decoded and encoded once as JPEG, since the page could not show it otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.camera import CameraModel
from common.messages import camera_frame, codec
from common.messages.codec import MessageError
from common.messages.image import decode_image, jpeg_size

JPEG_QUALITY = 85  # only for a colour image that did not arrive as JPEG


@dataclass(frozen=True)
class CameraImage:
    """One frame as the page shows it: ``jpeg`` is None when the frame carried no colour image."""

    robot: str
    seq: int
    stamp_ns: int
    camera: dict[str, float]  # fx, fy, cx, cy, width, height, height_m, pitch_rad (camera_frame.CAMERA_FIELDS)
    jpeg: bytes | None
    reencoded: bool = False  # the colour image arrived as raw or PNG and was encoded here

    @property
    def nbytes(self) -> int:
        return len(self.jpeg or b"")


def camera_image(data: bytes) -> CameraImage:
    """The ``CameraImage`` of a ``growl.camera_frame`` payload; ``MessageError`` naming the field when
    the envelope, the robot, seq, stamp, camera or colour image is wrong (the depth is not checked:
    the page never shows it)."""
    w = camera_frame.SCHEMA
    obj = codec.unpack(data, camera_frame.SCHEMA, camera_frame.VERSION)
    camera = camera_frame.decode_camera(codec.field(obj, "camera", w), f"{w}.camera")
    try:  # the event projects facing arrows with it: refused here, not later in a page's stream
        CameraModel.from_dict(camera)
    except ValueError as exc:
        raise MessageError(f"{w}.camera: {exc}") from None
    robot = codec.as_id(codec.field(obj, "robot", w), f"{w}.robot")
    seq = codec.as_int(codec.field(obj, "seq", w), f"{w}.seq", 0)
    stamp_ns = codec.as_stamp(codec.field(obj, "stamp_ns", w), f"{w}.stamp_ns")
    rgb = codec.field(obj, "rgb", w)
    if rgb is None:
        return CameraImage(robot, seq, stamp_ns, camera, None)
    size = (int(camera["height"]), int(camera["width"]))
    m = codec.as_map(rgb, f"{w}.rgb")
    if m.get("format") == "jpeg":
        shape = codec.as_list(codec.field(m, "shape", f"{w}.rgb"), f"{w}.rgb.shape", 3)
        if list(shape) != [*size, 3]:
            raise MessageError(f"{w}.rgb.shape: {list(shape)} does not match the camera's {size[1]}x{size[0]} colour image")
        data_field = codec.field(m, "data", f"{w}.rgb")
        if not isinstance(data_field, (bytes, bytearray)) or not data_field:
            raise MessageError(f"{w}.rgb.data: must be non-empty bytes")
        width, height = jpeg_size(data_field, f"{w}.rgb")
        if (height, width) != size:
            raise MessageError(f"{w}.rgb: the jpeg header says {width}x{height}, the camera {size[1]}x{size[0]}")
        return CameraImage(robot, seq, stamp_ns, camera, bytes(data_field))
    image = decode_image(rgb, f"{w}.rgb", dtype="|u1", ndim=3)
    if image.shape[:2] != size:
        raise MessageError(f"{w}.rgb: {image.shape[1]}x{image.shape[0]} does not match the camera's {size[1]}x{size[0]}")
    ok, buf = cv2.imencode(
        ".jpg", cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]
    )
    if not ok:
        raise MessageError(f"{w}.rgb: OpenCV could not encode the colour image as JPEG")
    return CameraImage(robot, seq, stamp_ns, camera, buf.tobytes(), reencoded=True)
