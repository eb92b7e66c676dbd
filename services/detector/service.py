"""The detector service: ``<ns>/<robot>/camera/rgbd`` in, ``<ns>/<robot>/detections`` out.

A thin runner around ``DetectorStep``; latest frame only, so a slow backend skips frames instead of
lagging behind the camera.
"""

from __future__ import annotations

import logging
from typing import Any

from common.keys import Keys
from common.messages import camera_frame, detections
from common.messages.camera_frame import CameraFrame
from common.messages.detections import Detections
from common.runtime.service import ServiceRuntime
from common.runtime.standby import await_activation
from common.runtime.step_loop import StepLoop
from common.runtime.zenoh_config import ZenohSettings
from services.detector.backends import make_backend
from services.detector.step_payload import DetectorStep

log = logging.getLogger("growl.detector")
LATEST_OF = 3  # frames queued; only the newest valid one is processed


def run_detector(
    keys: Keys,
    settings: ZenohSettings,
    backend_name: str,
    options: dict[str, Any],
    camera_pose: dict[str, float] | None = None,
    colour_signatures: bool = True,
) -> int:
    backend = make_backend(backend_name, **options)
    await_activation("detector", log)  # a supervisor's warm spare waits here, loaded (standby.py)
    config = {
        "backend": backend_name,
        **{f"option.{k}": v for k, v in options.items()},
        **{f"camera.{k}": v for k, v in (camera_pose or {}).items()},
        "colour_signatures": colour_signatures,
    }
    with ServiceRuntime("detector", keys, settings, config, logger=log) as rt:
        step = DetectorStep(backend, rt.incarnation, camera_pose=dict(camera_pose or {}), colour_signatures=colour_signatures)
        rt.subscribe(keys.camera_frame, capacity=LATEST_OF)
        pub = rt.publisher(keys.detections, detections.SCHEMA, "DATA_HIGH")
        described = {k: v for k, v in backend.describe().items() if isinstance(v, (str, int, float, bool))}
        rt.ready({"id": step.model_id, "sha256": step.sha256, **described, "backend": backend.name})

        def decode(data: bytes) -> CameraFrame:
            return camera_frame.decode(data, with_rgb=step.needs_rgb)

        def publish(out: Detections) -> None:
            pub.put(detections.encode(out))

        # any exception of the step (a frame the camera model or the backend fails on) rejects the frame, not the service
        StepLoop(rt, decode, step, publish).run()
    return 0
