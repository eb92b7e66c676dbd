"""``python -m services.grouper watch [--picture PATH] [--duration S]``: follow a running system.

Prints the groups whenever they change (group sizes or places; see ``group_signature``) and, with
``--picture``, keeps writing a picture of the latest result (camera frame with boxes and facing
arrows beside the top-down groups). When the camera frames carry ground truth (the demo source),
it also prints the running Setti F1 at T=2/3.
"""

from __future__ import annotations

import argparse
import collections
import signal
import statistics
import sys
import threading
import time

from common.runtime.service_args import add_service_arguments, keys_from_args
from common.runtime.zenoh_config import open_session, settings_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--picture", default=None, help="PNG file to write and refresh")
    parser.add_argument("--every", type=float, default=1.0, help="seconds between picture refreshes (default %(default)s)")
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    parser.add_argument("--quiet", action="store_true", help="do not print every change, only the summary")
    add_service_arguments(parser, default_mode="client")


def group_signature(g) -> tuple:
    """What "the groups changed" means here: a published group track appeared, dissolved or changed
    members (growl.groups v2 ids are group tracks, stable from frame to frame)."""
    return tuple(sorted((e.id, e.members) for e in g.groups))


def run(args: argparse.Namespace) -> int:
    from common.camera import CameraModel
    from common.group_metric import score_frame, score_frames
    from common.messages import MessageError, camera_frame, groups
    from common.runtime.inbox import Inbox
    from common.truth_match import relabel
    from services.grouper.client import format_groups
    from services.grouper.viewer import compose, write_picture

    keys = keys_from_args(args)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    inbox = Inbox()
    frames: collections.OrderedDict[int, tuple[bytes, camera_frame.CameraFrame]] = collections.OrderedDict()
    truths, found, latencies = [], [], []
    received = 0
    last_members = None
    next_picture = 0.0
    end = None if args.duration is None else time.monotonic() + args.duration
    try:
        session = open_session(settings_from_args(args))
    except ConnectionError as exc:
        print(f"watch: {exc}", file=sys.stderr)
        return 1
    with session:
        subs = [
            session.declare_subscriber(keys.groups, inbox.add(keys.groups, 1)),
            session.declare_subscriber(keys.camera_frame, inbox.add(keys.camera_frame, 16)),
        ]
        print(f"watching {keys.groups} (camera {keys.camera_frame})", flush=True)
        while not stop.is_set() and (end is None or time.monotonic() < end):
            for item in inbox.wait(0.2):
                try:
                    if item.key == keys.camera_frame:
                        f = camera_frame.decode(item.data, with_rgb=False)
                        frames[f.seq] = (item.data, f)
                        while len(frames) > 32:
                            frames.popitem(last=False)
                        continue
                    g = groups.decode(item.data)
                except MessageError as exc:
                    print(f"skipped a bad payload on {item.key}: {exc}", flush=True)
                    continue
                received += 1
                latencies.append(g.latency_ms)
                match = frames.get(g.seq)
                score = ""
                if match is not None and match[1].truth is not None:
                    truth = match[1].truth
                    mine = relabel(g.member_groups(), {p.id: p.box for p in g.people}, truth.boxes)
                    truths.append(truth.groups)
                    found.append(mine)
                    score = (
                        f"  [frame F1 {score_frame(truth.groups, mine).f1:.2f}, running F1 {score_frames(truths, found).f1:.2f}]"
                    )
                signature = group_signature(g)
                if signature != last_members and not args.quiet:
                    last_members = signature
                    print(format_groups(g) + score, flush=True)
                if args.picture and time.monotonic() >= next_picture:
                    next_picture = time.monotonic() + args.every
                    rgb = camera = None
                    if match is not None:
                        full = camera_frame.decode(match[0])
                        rgb, camera = full.rgb, CameraModel.from_dict(full.camera)
                    write_picture(args.picture, compose(g, rgb, camera))
        for sub in subs:
            sub.undeclare()
    summary = f"{received} groups payloads"
    if latencies:
        summary += f", latency camera->groups median {statistics.median(latencies):.1f} ms"
    if truths:
        sc = score_frames(truths, found)
        summary += f", Setti F1@2/3 {sc.f1:.3f} over {sc.frames} frames with ground truth"
    print(summary, flush=True)
    return 0 if received else 1
