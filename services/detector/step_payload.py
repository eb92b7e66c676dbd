"""The detector's pure step: a ``growl.camera_frame`` in, a ``growl.detections`` payload out.

Wraps the perception step ``services.detector.step.detect_people``; no Zenoh here. With
``colour_signatures`` on (the default) and a colour image in the frame, each detection also
carries its person's clothing colours (``common.colour_signature``), which the tracker uses to give
a person who comes back into view their old id.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from common.camera import CameraModel
from common.colour_signature import frame_signatures
from common.messages.camera_frame import CameraFrame
from common.messages.detections import Detections
from common.messages.trace import Stage
from services.detector.backends.base import DetectorBackend
from services.detector.step import detect_people

# backends that look at colour; the others never need the JPEG decoded
RGB_BACKENDS = frozenset({"hog", "onnx"})


def backend_identity(backend: DetectorBackend) -> tuple[str, str]:
    """(model_id, sha256) of a backend: the model id and hash it describes, else its name and ""."""
    d = backend.describe()
    model_id = str(d.get("model_id") or d.get("model") or backend.name)
    return model_id, str(d.get("sha256", ""))


@dataclass
class DetectorStep:
    backend: DetectorBackend
    incarnation: str = ""
    clock: Callable[[], int] = time.time_ns
    camera_pose: dict[str, float] = field(default_factory=dict)  # overrides of height_m / pitch_rad
    colour_signatures: bool = True  # measure each person's clothing colours (needs the colour image decoded)

    def __post_init__(self) -> None:
        self.model_id, self.sha256 = backend_identity(self.backend)
        self.needs_rgb = self.backend.name in RGB_BACKENDS or self.colour_signatures

    def __call__(self, frame: CameraFrame, received_ns: int) -> Detections:
        camera_map = {**frame.camera, **self.camera_pose}
        camera = CameraModel.from_dict(camera_map)
        truth = dict(frame.truth.boxes) if frame.truth is not None else None
        found = detect_people(self.backend, frame.rgb, frame.depth_mm, camera, truth_boxes=truth)
        if self.colour_signatures and frame.rgb is not None and found:
            signatures = frame_signatures(frame.rgb, frame.depth_mm, [d.box for d in found])
            found = [replace(d, colours=sig) for d, sig in zip(found, signatures)]
        stage = Stage("detector", self.model_id, self.sha256, self.incarnation, received_ns, self.clock())
        return Detections(
            robot=frame.robot,
            seq=frame.seq,
            stamp_ns=frame.stamp_ns,
            camera=camera_map,
            detections=tuple(found),
            trace=(stage,),
            odom=frame.odom,  # the robot's pose travels with the frame's detections to the tracker
        )
