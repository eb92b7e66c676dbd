"""Every bound a decoder enforces on an incoming payload, named and sized in one place.

A payload from the network is hostile until checked: without bounds one small message can make a
service allocate gigabytes (a 140 KB PNG that inflates to 8000x8000 pixels, a msgpack file of
empty maps that become Python dicts 60 times their wire size) or work for minutes (10,000
detection boxes, each costing the orientation network a crop). The decoders in this package check
each limit below *before* the expensive step it guards (unpacking, image decoding, the service's
step) and reject the payload with ``codec.LimitError``, a ``MessageError`` whose text names the field,
what it got and the limit, e.g. ``growl.detections.detections: 10000 entries > limit 32``.

The values are chosen to be far above what the pipeline meets in use (a Kinect-class camera:
640x480 at up to a few tens of people in view; trackers reporting a room of people) and low
enough that one payload at the limits keeps a service busy for less than a second
(``python -m benchmarks.bench_fuzz`` measures the detector on a 2048x2048 frame, the orientation
step on 32 boxes and the grouper on 256 people; docs/RESULTS.md, "Fuzz"). docs/PROTOCOL.md
("Limits") lists them for other implementations.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    """The bounds; ``LIMITS`` is the one instance every decoder uses."""

    # -- whole payload (checked on the raw bytes, before msgpack parses anything) ---------------
    # per schema: a camera frame carries images, the others only small fields
    camera_frame_bytes: int = 24 * 1024 * 1024  # raw 2048x2048 depth (8 MiB) + raw RGB (12 MiB) fit
    detections_bytes: int = 256 * 1024
    people_bytes: int = 256 * 1024  # 256 people with boxes and tracks take ~50 KB
    groups_bytes: int = 8 * 1024 * 1024  # people plus the pair-probability matrix
    service_info_bytes: int = 256 * 1024
    # -- inside msgpack (passed to its unpacker: bounds each container and the total) -----------
    wire_container_len: int = 65_536  # entries of one msgpack array or map
    # entries of all arrays and maps of one payload together (each container counts one more): a
    # full people payload (256 people) has ~3,500; the count stops a parse of tiny maps early
    wire_total_entries: int = 20_000
    wire_str_bytes: int = 65_536  # one msgpack string (fields have tighter limits below)
    # -- images --------------------------------------------------------------------------------
    image_side_px: int = 4096  # width and height each
    image_pixels: int = 2048 * 2048  # width x height
    # -- camera intrinsics and pose ------------------------------------------------------------
    focal_px: tuple[float, float] = (1.0, 100_000.0)  # fx, fy
    principal_margin: float = 1.0  # cx in [-m*width, (1+m)*width], cy likewise with height
    camera_height_m: tuple[float, float] = (0.01, 10.0)  # height_m, metres
    pitch_abs_rad: float = 1.5  # |pitch_rad| (just short of straight down/up, pi/2)
    camera_entries: int = 32  # entries of a camera map (the eight fields plus extensions)
    # -- per-frame counts ----------------------------------------------------------------------
    # boxes of one frame: each costs the orientation service a depth crop through its network, a
    # placement and a track update (32 boxes: see bench_fuzz's "step at the limits", about 0.2 s on
    # one core); a Kinect-class view holds ~20 people at most
    detections: int = 32
    people: int = 256  # people of one frame: the grouper's cost grows with their pairs
    groups: int = 128  # groups of one frame (at least two people each)
    trace_stages: int = 16
    truth_entries: int = 256  # boxes, groups and people of a synthetic frame's truth each
    # -- numbers -------------------------------------------------------------------------------
    # a capture stamp later than the receiver's clock by more than this is refused: the stages skip
    # frames not newer than the last one, so one stamp far in the future would freeze them
    stamp_future_s: float = 60.0
    pixel_abs: float = 1e6  # any box coordinate, pixels
    position_abs_m: float = 1e6  # any floor coordinate or depth, metres
    angle_abs_rad: float = 1e6  # theta: any finite angle is meaningful, but not 1e300
    # -- strings -------------------------------------------------------------------------------
    id_chars: int = 64  # robot, person ids, sha256, frame_id, service names
    name_chars: int = 256  # source, model ids, method, incarnation, host, status, other text
    text_chars: int = 4096  # free text: last_rejection, config values
    info_entries: int = 128  # entries of service_info's model, versions, config maps

    def payload_bytes(self, schema: str) -> int:
        """The largest payload accepted for ``schema`` (the largest of all for an unknown one)."""
        by_schema = {
            "growl.camera_frame": self.camera_frame_bytes,
            "growl.detections": self.detections_bytes,
            "growl.people": self.people_bytes,
            "growl.groups": self.groups_bytes,
            "growl.service_info": self.service_info_bytes,
        }
        return by_schema.get(schema, max(by_schema.values()))


LIMITS = Limits()
