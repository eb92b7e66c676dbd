"""``growl.camera_frame`` v1: one RGB-D frame from a camera, published on ``<ns>/<robot>/camera/rgbd``.

Fields (msgpack map):

=========  ==========================================================================================
schema     ``"growl.camera_frame"``
v          ``1``
robot      robot id (str)
seq        frame sequence number (int >= 0), increasing per source; downstream payloads carry it
stamp_ns   capture time, ns since the Unix epoch (int)
source     who produced it, e.g. ``"demo"`` or ``"kinect"`` (str)
camera     intrinsics and pose: ``fx, fy, cx, cy, width, height, height_m, pitch_rad`` (numbers)
depth      depth image (H, W) uint16, millimetres, 0 = no reading; ``raw`` or ``png`` (image.py)
rgb        colour image (H, W, 3) uint8 RGB, ``raw`` or ``jpeg``, or nil
truth      nil, or ground truth from a synthetic source: ``{"boxes": {id: [x0,y0,x1,y1]},
           "groups": [[id, ...], ...], "people": [{"id","x","y","theta"}, ...]}`` (robot frame).
           Used by the ``truth`` detector backend and for scoring; real cameras send nil.
odom       optional (minor revision): the robot's pose when the frame was taken, from its odometry,
           ``{"x": m, "y": m, "yaw": rad CCW, "frame_id": "odom"}``; absent or nil: unknown (a
           fixed robot). Downstream stages then track and group in ``frame_id`` instead of ``robot``.
=========  ==========================================================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any

import numpy as np

from common.messages import codec
from common.messages.codec import MessageError
from common.messages.image import decode_image, encode_image
from common.messages.limits import LIMITS

SCHEMA = "growl.camera_frame"
VERSION = 1
CAMERA_FIELDS = ("fx", "fy", "cx", "cy", "width", "height", "height_m", "pitch_rad")


@dataclass(frozen=True)
class FrameTruth:
    """Ground truth a synthetic source knows: boxes of visible people, their groups and positions."""

    boxes: dict[str, tuple[float, float, float, float]] = dc_field(default_factory=dict)
    groups: tuple[tuple[str, ...], ...] = ()
    people: tuple[dict[str, float | str], ...] = ()  # {"id", "x", "y", "theta"} in the robot frame


@dataclass(frozen=True)
class OdomPose:
    """The robot's pose in a world-fixed odometry frame: ``x``, ``y`` metres, ``yaw`` radians CCW
    from that frame's +x, and the frame's name (``frame_id``, e.g. ``"odom"``). People measured in
    the robot frame are moved into ``frame_id`` with it, so that tracks survive the robot turning."""

    x: float
    y: float
    yaw: float
    frame_id: str = "odom"


@dataclass(frozen=True)
class CameraFrame:
    robot: str
    seq: int
    stamp_ns: int
    camera: dict[str, float]
    depth_mm: np.ndarray  # (H, W) uint16
    rgb: np.ndarray | None = None  # (H, W, 3) uint8 RGB
    source: str = ""
    truth: FrameTruth | None = None
    odom: OdomPose | None = None


def encode(msg: CameraFrame, rgb_format: str = "jpeg", depth_format: str = "raw", jpeg_quality: int = 85) -> bytes:
    """Serialise; ``rgb_format`` is ``jpeg`` or ``raw``, ``depth_format`` is ``raw`` or ``png``."""
    if depth_format not in ("raw", "png"):
        raise MessageError(f"{SCHEMA}: depth_format must be 'raw' or 'png' (depth is never lossy), got {depth_format!r}")
    if rgb_format not in ("raw", "jpeg", "png"):
        raise MessageError(f"{SCHEMA}: rgb_format must be 'jpeg', 'png' or 'raw', got {rgb_format!r}")
    camera = decode_camera(msg.camera, f"{SCHEMA}.camera")
    _check_images(msg.depth_mm, msg.rgb, camera, SCHEMA)
    truth = None
    if msg.truth is not None:
        truth = {
            "boxes": {str(k): [float(v) for v in box] for k, box in msg.truth.boxes.items()},
            "groups": [list(map(str, g)) for g in msg.truth.groups],
            "people": [dict(p) for p in msg.truth.people],
        }
    return codec.pack(
        SCHEMA,
        VERSION,
        {
            "robot": msg.robot,
            "seq": int(msg.seq),
            "stamp_ns": int(msg.stamp_ns),
            "source": msg.source,
            "camera": camera,
            "depth": encode_image(msg.depth_mm, depth_format),
            "rgb": None if msg.rgb is None else encode_image(msg.rgb, rgb_format, jpeg_quality),
            "truth": truth,
            **({} if msg.odom is None else {"odom": encode_odom(msg.odom)}),
        },
    )


def decode(data: bytes, with_rgb: bool = True) -> CameraFrame:
    """Parse and validate. ``with_rgb=False`` skips decoding the colour image (depth-only consumers)."""
    obj = codec.unpack(data, SCHEMA, VERSION)
    w = SCHEMA
    camera = decode_camera(codec.field(obj, "camera", w), f"{w}.camera")
    depth = decode_image(codec.field(obj, "depth", w), f"{w}.depth", dtype="<u2", ndim=2)
    rgb_field = codec.field(obj, "rgb", w)
    rgb = None
    if rgb_field is not None and with_rgb:
        rgb = decode_image(rgb_field, f"{w}.rgb", dtype="|u1", ndim=3)
    _check_images(depth, rgb, camera, w)
    return CameraFrame(
        robot=codec.as_id(codec.field(obj, "robot", w), f"{w}.robot"),
        seq=codec.as_int(codec.field(obj, "seq", w), f"{w}.seq", 0),
        stamp_ns=codec.as_stamp(codec.field(obj, "stamp_ns", w), f"{w}.stamp_ns"),
        camera=camera,
        depth_mm=depth,
        rgb=rgb,
        source=codec.as_str(obj.get("source", ""), f"{w}.source"),
        truth=_decode_truth(obj.get("truth"), f"{w}.truth"),
        odom=decode_odom(obj.get("odom"), f"{w}.odom"),
    )


def encode_odom(pose: OdomPose) -> dict[str, Any]:
    """The wire map of a robot pose (``decode_odom`` checks it)."""
    return {"x": float(pose.x), "y": float(pose.y), "yaw": float(pose.yaw), "frame_id": pose.frame_id}


def decode_odom(value: Any, where: str) -> OdomPose | None:
    """An optional robot pose: nil or absent is None; otherwise finite ``x``, ``y``, ``yaw`` and a
    non-empty ``frame_id`` string, each named when wrong."""
    if value is None:
        return None
    m = codec.as_map(value, where, LIMITS.camera_entries)
    frame_id = codec.as_id(codec.field(m, "frame_id", where), f"{where}.frame_id")
    if not frame_id:
        raise MessageError(f"{where}.frame_id: must be a non-empty frame name, e.g. 'odom'")
    x, y = (codec.as_float(codec.field(m, k, where), f"{where}.{k}", LIMITS.position_abs_m) for k in ("x", "y"))
    yaw = codec.as_float(codec.field(m, "yaw", where), f"{where}.yaw", LIMITS.angle_abs_rad)
    return OdomPose(x, y, yaw, frame_id)


def decode_camera(value: Any, where: str) -> dict[str, float]:
    """The camera map: every field of ``CAMERA_FIELDS`` a finite number within the limits of
    ``limits.py`` (focal lengths, principal point near the image, height above the floor, pitch),
    width/height positive ints within the image limits. A bad value is refused here, before a
    detector turns it into a grid or rays (``fx=5e-324`` made the depth backend's grid infinite)."""
    m = codec.as_map(value, where, LIMITS.camera_entries)
    out: dict[str, float] = {}
    for key in CAMERA_FIELDS:
        out[key] = codec.as_float(codec.field(m, key, where), f"{where}.{key}")
    for key in ("width", "height"):
        out[key] = codec.as_int(m[key], f"{where}.{key}", 1, LIMITS.image_side_px)
    codec.check_image_size(int(out["width"]), int(out["height"]), where)
    lo, hi = LIMITS.focal_px
    for key in ("fx", "fy"):
        codec.check_range(out[key], lo, hi, f"{where}.{key}")
    margin = LIMITS.principal_margin
    for key, size in (("cx", out["width"]), ("cy", out["height"])):
        codec.check_range(out[key], -margin * size, (1 + margin) * size, f"{where}.{key}")
    codec.check_range(out["height_m"], *LIMITS.camera_height_m, f"{where}.height_m")
    codec.check_range(out["pitch_rad"], -LIMITS.pitch_abs_rad, LIMITS.pitch_abs_rad, f"{where}.pitch_rad")
    for key, v in m.items():  # extra, forward-compatible entries are kept if numeric
        if key not in out and isinstance(v, (int, float)) and not isinstance(v, bool):
            out[codec.as_id(key, f"{where} key")] = v
    return out


def _decode_truth(value: Any, where: str) -> FrameTruth | None:
    if value is None:
        return None
    n = LIMITS.truth_entries
    m = codec.as_map(value, where)
    boxes_m = codec.as_map(m.get("boxes", {}), f"{where}.boxes", n)
    boxes = {codec.as_id(k, f"{where}.boxes key"): codec.as_box(b, f"{where}.boxes.{k}") for k, b in boxes_m.items()}
    groups = tuple(
        tuple(codec.as_id(pid, f"{where}.groups[{i}][{j}]") for j, pid in enumerate(codec.as_list(g, f"{where}.groups[{i}]", n)))
        for i, g in enumerate(codec.as_list(m.get("groups", []), f"{where}.groups", n))
    )
    people: list[dict[str, float | str]] = []
    for i, p in enumerate(codec.as_list(m.get("people", []), f"{where}.people", n)):
        pm = codec.as_map(p, f"{where}.people[{i}]")
        people.append(
            {
                "id": codec.as_id(codec.field(pm, "id", f"{where}.people[{i}]"), f"{where}.people[{i}].id"),
                **{
                    k: codec.as_float(codec.field(pm, k, f"{where}.people[{i}]"), f"{where}.people[{i}].{k}", bound)
                    for k, bound in (("x", LIMITS.position_abs_m), ("y", LIMITS.position_abs_m), ("theta", LIMITS.angle_abs_rad))
                },
            }
        )
    return FrameTruth(boxes=boxes, groups=groups, people=tuple(people))


def _check_images(depth: np.ndarray, rgb: np.ndarray | None, camera: dict[str, float], where: str) -> None:
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise MessageError(f"{where}.depth: must be (H, W) uint16 millimetres, got {depth.dtype} {depth.shape}")
    h, w = depth.shape
    if (int(camera["height"]), int(camera["width"])) != (h, w):
        raise MessageError(f"{where}: depth is {w}x{h} but camera says {camera['width']}x{camera['height']}")
    if rgb is not None and (rgb.dtype != np.uint8 or rgb.shape != (h, w, 3)):
        raise MessageError(f"{where}.rgb: must be ({h}, {w}, 3) uint8 like the depth image, got {rgb.dtype} {rgb.shape}")
