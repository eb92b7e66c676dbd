"""The orientation service: ``<ns>/<robot>/detections`` + ``<ns>/<robot>/camera/rgbd`` in,
``<ns>/<robot>/people`` out.

Depth frames go into a small bounded buffer (camera input keeps the 4 most recent frames, the
buffer 8) and detections (latest only) are joined with the depth frame of the same ``seq``.
"""

from __future__ import annotations

import logging

import numpy as np

from common.keys import Keys
from common.messages import camera_frame, detections, people
from common.runtime.service import ServiceRuntime
from common.runtime.standby import await_activation
from common.runtime.step_loop import guarded
from common.runtime.zenoh_config import ZenohSettings
from services.orientation.step_payload import Joiner, OrientationStep, TrackerParams

log = logging.getLogger("growl.orientation")


def run_orientation(
    keys: Keys,
    settings: ZenohSettings,
    model: str | None,
    mode: str,
    buffer_size: int = 8,
    threads: int = 1,
    camera_pose: dict[str, float] | None = None,
    runtime: str = "torch",
    tracking: TrackerParams | None = TrackerParams(),  # noqa: B008 (frozen)  None: per-frame people, no tracks
) -> int:
    import torch

    torch.set_num_threads(threads)
    from services.orientation.orientation_model import OrientationModel

    orientation_model = OrientationModel.load(model, runtime=runtime)
    # warm up (first torch call allocates and picks kernels: ~5x slower) before declaring ready
    orientation_model.predict(np.full((480, 640), 2500, np.uint16), [(200.0, 60.0, 280.0, 420.0)])
    await_activation("orientation", log)  # a supervisor's warm spare waits here, loaded (standby.py)
    config = {
        "model_path": model or "",
        "mode": mode,
        "runtime": runtime,
        "depth_buffer": buffer_size,
        "torch_threads": threads,
        **{f"camera.{k}": v for k, v in (camera_pose or {}).items()},
    }
    with ServiceRuntime("orientation", keys, settings, config, logger=log) as rt:
        report = lambda cause, line: rt.reject_input(keys.detections, cause, ValueError(line))  # noqa: E731  tracking events
        pose = dict(camera_pose or {})
        step = OrientationStep(orientation_model, mode, rt.incarnation, camera_pose=pose, tracking=tracking, report=report)
        joiner = Joiner(buffer_size)
        rt.subscribe(keys.camera_frame, capacity=4)
        rt.subscribe(keys.detections, capacity=3)  # only the newest valid one is processed
        pub = rt.publisher(keys.people, people.SCHEMA, "DATA_HIGH")
        rt.ready({"id": step.model_id, "sha256": step.sha256, "mode": mode})
        while rt.running:
            items = rt.inbox.wait(0.5)
            results = []
            for item in (i for i in items if i.key == keys.camera_frame):  # every depth frame may be needed
                try:
                    results.append(joiner.add_depth(camera_frame.decode(item.data, with_rgb=False), item.received_ns))
                except Exception as exc:  # a malformed frame (MessageError) or any failure on it: reject, go on
                    rt.reject(item, exc)
            newest = rt.latest_valid([i for i in items if i.key == keys.detections], guarded(detections.decode))
            if newest is not None:
                results.append(joiner.add_detections(newest[1], newest[0].received_ns))
            for result in results:
                for reason in result.unmatched:
                    rt.unmatched(reason)
                for dets, received_ns, depth in result.ready:
                    try:
                        out = step(dets, depth, received_ns)
                        payload = people.encode(out)
                    except Exception as exc:  # e.g. boxes outside the depth image; never ends the service
                        rt.reject_input(keys.detections, f"seq {dets.seq}", exc)
                        continue
                    rt.count("processed")
                    pub.put(payload)
                    rt.published()
    return 0
