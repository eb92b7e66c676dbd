"""The orientation service's pure step: ``growl.detections`` + the matching depth frame in,
``growl.people`` out.

Wraps the perception step ``services.orientation.step.orient_and_place`` (biternion CNN on depth
crops, then placement on the floor plane); each person carries the detection it was placed from,
so its box and score are the detector's. No Zenoh here. ``Joiner`` pairs detections with depth
frames by sequence number.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from common.camera import CameraModel
from common.messages.camera_frame import CameraFrame
from common.messages.detections import Detections
from common.messages.people import People, PersonEntry
from common.messages.trace import Stage
from services.orientation.depth_buffer import DepthBuffer


@dataclass
class OrientationStep:
    estimator: Any  # services.orientation.estimator.OrientationEstimator (or anything with .predict)
    mode: str = "metric"
    incarnation: str = ""
    clock: Callable[[], int] = time.time_ns
    camera_pose: dict[str, float] = field(default_factory=dict)  # overrides of height_m / pitch_rad

    def __post_init__(self) -> None:
        self.model_id = str(getattr(self.estimator, "model_id", type(self.estimator).__name__))
        self.sha256 = str(getattr(self.estimator, "sha256", ""))

    def __call__(self, dets: Detections, depth: CameraFrame, received_ns: int) -> People:
        from services.orientation.step import orient_and_place

        if depth.seq != dets.seq:
            raise ValueError(f"depth frame seq {depth.seq} does not match detections seq {dets.seq}")
        camera = CameraModel.from_dict({**depth.camera, **self.camera_pose})
        found = list(dets.detections)
        placed = orient_and_place(depth.depth_mm, found, camera, self.estimator, mode=self.mode) if found else []
        people = tuple(
            PersonEntry(
                id=f"p{i}",
                x=float(p.x),
                y=float(p.y),
                theta=float(p.theta),
                detection=p.detection,
                depth_m=None if p.depth_m is None else float(p.depth_m),
            )
            for i, p in enumerate(placed)
        )
        stage = Stage("orientation", self.model_id, self.sha256, self.incarnation, received_ns, self.clock())
        return People(
            robot=dets.robot,
            seq=dets.seq,
            stamp_ns=dets.stamp_ns,
            people=people,
            frame_id="robot",
            source="orientation",
            trace=(*dets.trace, stage),
        )


@dataclass
class JoinResult:
    ready: list[tuple[Detections, int, CameraFrame]]  # (detections, their received_ns, depth frame)
    unmatched: list[str]  # reasons, one per detections payload given up on


class Joiner:
    """Pairs each detections payload with the depth frame of the same ``seq``.

    Depth frames usually arrive first (the detector is one hop further away). Detections whose
    depth frame has not arrived yet wait in one pending slot; a newer detections payload replaces
    them (latest only). Detections whose frame is missing while a newer frame has arrived are given
    up on (frames arrive in order; the camera input drops frames when this service is slow).
    """

    def __init__(self, capacity: int = 8) -> None:
        self.buffer = DepthBuffer(capacity)
        self.pending: tuple[Detections, int] | None = None

    def add_depth(self, frame: CameraFrame, received_ns: int) -> JoinResult:
        self.buffer.add(frame, received_ns)
        return self._flush()

    def add_detections(self, dets: Detections, received_ns: int) -> JoinResult:
        out = JoinResult([], [])
        if self.pending is not None:
            out.unmatched.append(f"detections seq {self.pending[0].seq} replaced by seq {dets.seq} before its depth frame came")
        self.pending = (dets, received_ns)
        flushed = self._flush()
        return JoinResult(flushed.ready, out.unmatched + flushed.unmatched)

    def _flush(self) -> JoinResult:
        out = JoinResult([], [])
        if self.pending is None:
            return out
        dets, received_ns = self.pending
        match = self.buffer.get(dets.seq)
        if match is not None:
            out.ready.append((dets, received_ns, match.frame))
            self.pending = None
            return out
        span = self.buffer.span()
        if span is not None and dets.seq < span[1]:  # frames arrive in order: a newer one came, this one never will
            out.unmatched.append(
                f"no depth frame for detections seq {dets.seq}: buffer holds seq {span[0]}..{span[1]} without it"
            )
            self.pending = None
        return out
