"""``python -m services.sources bag FILE [--rgb-topic T] [--depth-topic T] [--info-topic T] [--compressed]
[--no-colour] [--rate original|max] [--robot R] [--height-m H --pitch-deg P] [--loop]``.

Plays the RGB-D topics of an MCAP file or rosbag2 directory into the pipeline as ``growl.camera_frame``
on ``<ns>/<robot>/camera/rgbd`` (stamp = the depth image's header stamp). Topic choice, pairing and
what a recording made by ``record`` keeps (its seq, camera mount, truth): ``services/sources/bag_player.py``.

``--rate original`` sends each frame when its stamp comes, relative to the first (the bag's own
pace); ``--rate max`` waits for the three services' liveliness tokens, then sends frame N+1 as soon
as the groups of frame N arrived on ``groups/<robot>`` (at most ``--groups-timeout`` seconds later,
then it goes on and counts a timeout), so nothing is dropped by the services' latest-only queues
and the run takes as long as the pipeline needs.

A file not made by ``record`` needs the camera's mount (``--height-m``, ``--pitch-deg``; env
``GROWL_CAMERA_HEIGHT``, ``GROWL_CAMERA_PITCH`` in radians): ROS images do not say how the camera
is mounted, and the people's floor positions depend on it. ``--loop`` plays the file again and
again, each pass shifted in seq and stamp to follow the one before (the trackers refuse stamps
that go back). A JPEG colour image is published as it is.

Bad input (missing or corrupt file, a named topic the file lacks, a topic of the wrong type): one
line naming the file, topic and what was wrong, exit status 2. Ends with a summary line: frames
sent, seconds, frames per second, and the counters of what was skipped.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from common.runtime.service import setup_logging
from common.runtime.service_args import add_service_arguments, keys_from_args
from common.runtime.zenoh_config import open_session, settings_from_args

log = logging.getLogger("growl.bag")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="an MCAP file or a rosbag2 directory (sqlite3 or MCAP storage)")
    topics = parser.add_argument_group("topics (default: a `record` file's own, else RealSense's, see below)")
    topics.add_argument("--rgb-topic", default=None, help="colour: sensor_msgs/Image or CompressedImage")
    topics.add_argument("--depth-topic", default=None, help="depth: sensor_msgs/Image 16UC1 mm or 32FC1 m, aligned to colour")
    topics.add_argument("--info-topic", default=None, help="the depth image's sensor_msgs/CameraInfo")
    topics.add_argument("--compressed", action="store_true", help="play <rgb topic>/compressed (image_transport)")
    topics.add_argument("--no-colour", action="store_true", help="depth only: play no colour topic")
    parser.add_argument("--rate", choices=("original", "max"), default="original", help="pace (default %(default)s)")
    parser.add_argument(
        "--groups-timeout", type=float, default=5.0, help="--rate max: seconds to wait for a frame's groups (default %(default)s)"
    )
    parser.add_argument("--loop", action="store_true", help="play the file again at its end, until stopped")
    mount = parser.add_argument_group("camera mount (a `record` file's own by default; needed for any other file)")
    mount.add_argument(
        "--height-m",
        "--camera-height",
        dest="height_m",
        type=float,
        default=_env_float("GROWL_CAMERA_HEIGHT"),
        help="optical centre above the floor, metres (env GROWL_CAMERA_HEIGHT)",
    )
    mount.add_argument(
        "--pitch-deg", type=float, default=None, help="downward tilt, degrees (0 = level; or env GROWL_CAMERA_PITCH in radians)"
    )
    parser.add_argument(
        "--max-gap-ms", type=float, default=20.0, help="largest depth/colour stamp difference paired (default %(default)s)"
    )
    parser.add_argument(
        "--wait-subscriber", type=float, default=10.0, help="seconds to wait for a subscriber first (default %(default)s)"
    )
    parser.epilog = (
        "Default topics: those of a file made by `record`, else RealSense's "
        "/camera[/camera]/color/image_raw, aligned_depth_to_color/image_raw and aligned_depth_to_color/camera_info."
    )
    add_service_arguments(parser)


def _env_float(name: str) -> float | None:
    value = os.environ.get(name, "")
    try:
        return float(value) if value else None
    except ValueError:
        raise SystemExit(f"{name} must be a number, got {value!r}") from None


class GroupsWatcher:
    """The highest seq of the groups payloads of one robot received since it subscribed."""

    def __init__(self, session: Any, key: str) -> None:
        from common.messages import MessageError, groups

        self.highest = -1
        self.cond = threading.Condition()

        def on_sample(sample: Any) -> None:
            try:
                seq = groups.decode(sample.payload.to_bytes()).seq
            except MessageError:
                return
            with self.cond:
                self.highest = max(self.highest, seq)
                self.cond.notify_all()

        self.sub = session.declare_subscriber(key, on_sample)

    def wait_for(self, seq: int, timeout_s: float, stop: threading.Event) -> bool:
        """True once the groups of ``seq`` (or a later frame) arrived; False after ``timeout_s`` or on stop."""
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while self.highest < seq and not stop.is_set():
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(min(left, 0.2))
            return self.highest >= seq


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from common.cli import UserError
    from common.health import wait_alive
    from common.keys import SERVICES
    from common.messages import camera_frame
    from services.sources.bag_player import BagOptions, BagSource, PlayedFrame, frame_payload
    from services.sources.pacing import declare_source_publisher, stop_on_signals
    from services.sources.ros_rgbd import check_mount

    if not args.groups_timeout > 0:  # NaN too
        raise UserError(f"--groups-timeout must be > 0 seconds, got {args.groups_timeout}")
    if not args.max_gap_ms >= 0:
        raise UserError(f"--max-gap-ms must be >= 0 milliseconds, got {args.max_gap_ms}")
    if not args.wait_subscriber >= 0:
        raise UserError(f"--wait-subscriber must be >= 0 seconds, got {args.wait_subscriber}")
    pitch_rad = _env_float("GROWL_CAMERA_PITCH") if args.pitch_deg is None else math.radians(args.pitch_deg)
    pitch_flag = "--pitch-deg" if args.pitch_deg is not None else "env GROWL_CAMERA_PITCH"
    try:  # before the file is read: every frame would be refused with such a mount
        check_mount(args.height_m, pitch_rad, "--height-m (or env GROWL_CAMERA_HEIGHT)", pitch_flag)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    keys = keys_from_args(args)
    options = BagOptions(
        rgb_topic=args.rgb_topic,
        depth_topic=args.depth_topic,
        info_topic=args.info_topic,
        compressed=args.compressed,
        colour=not args.no_colour,
        robot=keys.robot,
        height_m=args.height_m,
        pitch_rad=pitch_rad,
        max_gap_ns=round(args.max_gap_ms * 1e6),
    )
    sent, timeouts, passes = 0, 0, 0
    seq_shift, stamp_shift = 0, 0
    first_sent: float | None = None
    first = BagSource(args.file, options)  # a bad file or topic is refused before anything else is set up
    stop = stop_on_signals()
    with first, open_session(settings_from_args(args)) as session:
        t = first.topics
        recorded = " (a recorded run: its seqs and camera mount)" if t.meta else ""
        log.info("playing %s: depth %s, colour %s, info %s%s", args.file, t.depth, t.rgb, t.info, recorded)
        watcher = GroupsWatcher(session, keys.groups) if args.rate == "max" else None
        pub = declare_source_publisher(session, keys.camera_frame, camera_frame.SCHEMA, args.wait_subscriber, stop, log)
        if watcher is not None:  # each service subscribes before it declares its token: seen, its routes are known
            missing = set(SERVICES) - wait_alive(session, keys, set(SERVICES), args.wait_subscriber)
            if missing:
                log.warning("services %s not alive after %.0f s; sending anyway", sorted(missing), args.wait_subscriber)
        source = first
        counters: dict[str, int] = {}
        while not stop.is_set():
            wall0, stamp0 = None, None
            last_seq, first_stamp, last_stamp, step = -1, None, None, None
            for played in source.frames():
                if stop.is_set():
                    break
                frame = played.frame
                first_stamp = frame.stamp_ns if first_stamp is None else first_stamp
                if last_stamp is not None and frame.stamp_ns > last_stamp:
                    step = frame.stamp_ns - last_stamp if step is None else min(step, frame.stamp_ns - last_stamp)
                last_stamp, last_seq = frame.stamp_ns, max(last_seq, frame.seq)
                if args.rate == "original":  # the bag's own pace, from the first frame's stamp
                    wall0, stamp0 = (time.monotonic(), frame.stamp_ns) if wall0 is None else (wall0, stamp0)
                    assert stamp0 is not None
                    if stop.wait(max(0.0, wall0 + (frame.stamp_ns - stamp0) / 1e9 - time.monotonic())):
                        break
                shifted = replace(frame, seq=frame.seq + seq_shift, stamp_ns=frame.stamp_ns + stamp_shift)
                pub.put(frame_payload(PlayedFrame(shifted, played.jpeg)))
                sent += 1
                first_sent = time.monotonic() if first_sent is None else first_sent
                if watcher is not None and not watcher.wait_for(shifted.seq, args.groups_timeout, stop) and not stop.is_set():
                    timeouts += 1
                    if timeouts <= 3:
                        log.warning("no groups for seq %d within %.1f s; going on", shifted.seq, args.groups_timeout)
            passes += 1
            for name, n in source.counters.items():
                counters[name] = counters.get(name, 0) + n
            for name, n in source.pairer.counters.items():
                counters[name] = counters.get(name, 0) + n
            if source is not first:
                source.__exit__()
            if not args.loop or first_stamp is None or last_stamp is None:
                break
            # the next pass follows this one: seqs after its last, stamps one frame period after its end
            seq_shift += last_seq + 1
            stamp_shift += last_stamp - first_stamp + (step or 1)
            source = BagSource(args.file, options)
        if watcher is not None:
            watcher.sub.undeclare()
    seconds = 0.0 if first_sent is None else time.monotonic() - first_sent  # from the first frame sent
    if sent == 0 and not stop.is_set():  # stopped before the first frame is no error; a file with none is
        raise UserError(f"{args.file}: no frame could be played: {first.why_no_frame()}")
    skipped = {k: v for k, v in sorted(counters.items()) if v and k not in ("frames", "paired", "depth_only")}
    print(
        f"played {sent} frames of {args.file} in {seconds:.1f} s ({sent / max(seconds, 1e-9):.1f} frames/s)"
        + (f", {passes} passes" if args.loop else "")
        + (f", {timeouts} groups timeouts" if watcher is not None else "")
        + (f"; skipped: {skipped}" if skipped else ""),
        flush=True,
    )
    return 0
