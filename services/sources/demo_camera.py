"""The demo camera: a stream of synthetic RGB-D frames in which groups form, change and leave.

Two worlds. ``DemoWorld`` (the default) renders a continuous simulation (``common.synthetic.world``):
people walk in, join a group, stand, leave for another group or walk out, each with one persistent
id in the frame truth, and the robot may turn or drive (``common.synthetic.robot_motion``); each
frame then carries the robot's pose in ``odom``. ``DemoScenario`` (``--world scenes``) is the older
sequence of independent scenes, kept for the tests and benchmarks whose figures were measured on it.

In the scene world the stream is a sequence of scenes. Each scene is a layout from ``common.synthetic.sample_layout``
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
from common.messages.camera_frame import CameraFrame, FrameTruth, OdomPose
from common.synthetic import render, sample_layout, sample_props
from common.synthetic.layout import SceneActor
from common.synthetic.robot_motion import RobotMotion
from common.synthetic.world import World, WorldConfig

WALK_SPEED_M_S = 0.8
SWAY_RAD = math.radians(3.0)
# A person becomes visible in the continuous world's truth at SHOW_PX unoccluded pixels and stays
# visible down to KEEP_PX: without that hysteresis a member at the back of a formation, swaying at
# the edge of visibility, would flicker in and out of the truth several times a second.
SHOW_PX = 800
KEEP_PX = 400


@dataclass(frozen=True)
class DemoFrame:
    """One rendered demo frame and the scene it belongs to (always 0 in the continuous world);
    ``odom`` is the robot's pose in the world when it can move (None for a still robot)."""

    scene: int
    rgb: np.ndarray
    depth_mm: np.ndarray
    truth: FrameTruth
    odom: OdomPose | None = None
    source: str = ""  # the camera frame's ``source``; empty: ``demo:scene<scene>``
    formations: tuple[str, ...] = ()  # continuous world: the identity of each of truth.groups (World.formation_key)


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


class DemoWorld:
    """Iterate ``frames()`` to get ``DemoFrame``s of a continuous world at ``rate_hz`` of simulated
    time. The people's world depends on ``seed`` (and ``config``) only; the robot's ``motion`` moves
    the camera through it. The renderer's noise has its own generator, so a moving robot sees
    exactly the people a still one sees."""

    def __init__(
        self,
        seed: int = 0,
        rate_hz: float = 10.0,
        camera: CameraModel = DEFAULT_CAMERA,
        render_scale: float = 1.0,
        motion: RobotMotion | None = None,
        config: WorldConfig | None = None,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        self.world = World(seed, config, camera)
        self.render_rng = np.random.default_rng([seed, 1])
        self.rate_hz = rate_hz
        self.camera = camera
        self.render_scale = render_scale
        self.motion = motion or RobotMotion()

    def frames(self) -> Iterator[DemoFrame]:
        dt = 1.0 / self.rate_hz
        index = 0
        shown: set[str] = set()
        while True:
            pose = self.motion.pose_at(index * dt)
            actors = self.world.actors_seen_from(pose)
            props = self.world.props_seen_from(pose)
            sf = render(actors, self.camera, self.render_rng, props=props, scale=self.render_scale, min_visible_px=KEEP_PX)
            shown = {a for a in sf.boxes if sf.visible_px[a] >= SHOW_PX or a in shown}
            visible = [a for a in actors if a.id in shown]
            people: tuple[dict[str, float | str], ...] = tuple(
                {"id": a.id, "x": float(a.x), "y": float(a.y), "theta": float(a.theta)} for a in visible
            )
            by_group: dict[int, list[str]] = {}
            for a in visible:
                if a.group is not None:
                    by_group.setdefault(a.group, []).append(a.id)
            kept = [(spot, tuple(g)) for spot, g in by_group.items() if len(g) >= 2]
            groups = tuple(g for _, g in kept)
            formations = tuple(self.world.formation_key(spot) for spot, _ in kept)
            truth = FrameTruth(boxes={a: sf.boxes[a] for a in shown}, groups=groups, people=people)
            odom = OdomPose(pose.x, pose.y, math.remainder(pose.yaw, 2 * math.pi)) if self.motion.moves else None
            yield DemoFrame(0, sf.rgb, sf.depth_mm, truth, odom, "demo:world", formations)
            self.world.step(dt)
            index += 1


def _walk(actor: SceneActor, dt: float) -> SceneActor:
    if not actor.walking:
        return actor
    return replace(
        actor, x=actor.x + WALK_SPEED_M_S * dt * math.cos(actor.theta), y=actor.y + WALK_SPEED_M_S * dt * math.sin(actor.theta)
    )


def camera_frame_message(frame: DemoFrame, robot: str, seq: int, stamp_ns: int, camera: CameraModel) -> CameraFrame:
    """The ``growl.camera_frame`` of a demo frame (with its truth and, if the robot moves, its odometry)."""
    return CameraFrame(
        robot=robot,
        seq=seq,
        stamp_ns=stamp_ns,
        camera=camera.to_dict(),
        depth_mm=frame.depth_mm,
        rgb=frame.rgb,
        source=frame.source or f"demo:scene{frame.scene}",
        truth=frame.truth,
        odom=frame.odom,
    )
