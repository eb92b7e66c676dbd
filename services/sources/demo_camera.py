"""The demo camera: a stream of synthetic RGB-D frames in which groups form, change and leave.

The stream is a sequence of scenes. Each scene is a layout from ``common.synthetic.sample_layout``
(F-formation groups, singletons, walkers) held for ``hold_s`` seconds; then the next scene is
sampled, so groups appear, change size and vanish. Within a scene the walkers walk (about 0.8 m/s
along their facing direction) and everyone sways a little, so consecutive frames differ. Every
frame carries its ground truth (visible people's boxes, positions and groups) for the ``truth``
detector backend and for scoring. Deterministic for a given seed.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from common.camera import DEFAULT_CAMERA, CameraModel
from common.messages.camera_frame import CameraFrame, FrameTruth
from common.synthetic import render, sample_layout, sample_props
from common.synthetic.layout import SceneActor

WALK_SPEED_M_S = 0.8
SWAY_RAD = math.radians(3.0)


@dataclass(frozen=True)
class DemoFrame:
    """One rendered demo frame and the scene it belongs to."""

    scene: int
    rgb: np.ndarray
    depth_mm: np.ndarray
    truth: FrameTruth


class DemoScenario:
    """Iterate ``frames()`` to get ``DemoFrame``s at ``rate_hz`` of simulated time."""

    def __init__(
        self,
        seed: int = 0,
        rate_hz: float = 10.0,
        hold_s: float = 4.0,
        camera: CameraModel = DEFAULT_CAMERA,
        render_scale: float = 1.0,
        layout: dict[str, Any] | None = None,
    ) -> None:
        if not rate_hz > 0 or not hold_s > 0:
            raise ValueError(f"rate_hz and hold_s must be > 0, got {rate_hz}, {hold_s}")
        self.rng = np.random.default_rng(seed)
        self.rate_hz = rate_hz
        self.frames_per_scene = max(1, int(round(hold_s * rate_hz)))
        self.camera = camera
        self.render_scale = render_scale
        self.layout = dict(layout or {})

    def _scene(self) -> tuple[list[SceneActor], Any]:
        actors = sample_layout(self.rng, camera=self.camera, **self.layout)
        return actors, sample_props(self.rng, actors, camera=self.camera)

    def frames(self) -> Iterator[DemoFrame]:
        scene = 0
        dt = 1.0 / self.rate_hz
        while True:
            actors, props = self._scene()
            for _ in range(self.frames_per_scene):
                shown = [replace(a, theta=a.theta + float(self.rng.normal(0.0, SWAY_RAD))) for a in actors]
                sf = render(shown, self.camera, self.rng, props=props, scale=self.render_scale)
                people: tuple[dict[str, float | str], ...] = tuple(
                    {"id": a.id, "x": float(a.x), "y": float(a.y), "theta": float(a.theta)} for a in sf.visible_actors
                )
                truth = FrameTruth(boxes=dict(sf.boxes), groups=tuple(tuple(g) for g in sf.groups), people=people)
                yield DemoFrame(scene, sf.rgb, sf.depth_mm, truth)
                actors = [_walk(a, dt) for a in actors]
            scene += 1


def _walk(actor: SceneActor, dt: float) -> SceneActor:
    if not actor.walking:
        return actor
    return replace(
        actor, x=actor.x + WALK_SPEED_M_S * dt * math.cos(actor.theta), y=actor.y + WALK_SPEED_M_S * dt * math.sin(actor.theta)
    )


def camera_frame_message(frame: DemoFrame, robot: str, seq: int, stamp_ns: int, camera: CameraModel) -> CameraFrame:
    return CameraFrame(
        robot=robot,
        seq=seq,
        stamp_ns=stamp_ns,
        camera=camera.to_dict(),
        depth_mm=frame.depth_mm,
        rgb=frame.rgb,
        source=f"demo:scene{frame.scene}",
        truth=frame.truth,
    )
