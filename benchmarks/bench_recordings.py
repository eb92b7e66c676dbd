"""Recordings: what ``record`` costs and stores, and how fast ``bag`` plays.

Offline (one process, no Zenoh): ``--frames`` demo frames at full resolution (640x480, JPEG colour,
raw depth, truth) and a groups payload per frame are converted and written as ``record``'s writer
thread does (``product_records`` + ``McapRecording.write``), with zstd chunks and without; then
the file is played as ``bag`` reads it (``BagSource.frames`` + ``frame_payload``: read, pair,
convert, encode the camera payload). Printed: median ms per frame for each, bytes per frame and MB
per second of a 10 fps camera.

``--pipeline S`` also runs the real thing on loopback: router, the three services, the recorder and
the demo camera at 10 fps for S seconds (``python -m services.sources record`` and ``demo``, separate
processes), then fresh services and ``bag --rate max``. Printed: the recorder's summary line (payloads,
MB, seconds), MB per second of recorded camera time, and the player's frames per second (frame N+1 sent once the
groups of frame N arrived, so this is the pipeline's own pace on this machine).

    python -m benchmarks.bench_recordings [--frames 60] [--pipeline 20]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from common.camera import DEFAULT_CAMERA
from common.messages import camera_frame, groups
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import PersonEntry
from common.ros.types import stamp_ns_of
from services.sources.bag_player import BagOptions, BagSource, frame_payload
from services.sources.demo_camera import DemoWorld, camera_frame_message
from services.sources.recording import McapRecording, RecordTopics, product_records

RATE_HZ = 10.0


def demo_payloads(n: int) -> list[tuple[bytes, bytes]]:
    """(camera payload, groups payload) of ``n`` demo frames at full resolution."""
    frames = DemoWorld(seed=0, rate_hz=RATE_HZ).frames()
    out = []
    t0 = time.time_ns()
    for seq in range(n):
        frame = next(frames)
        stamp = t0 + int(seq * 1e9 / RATE_HZ)
        cam = camera_frame.encode(camera_frame_message(frame, "bench", seq, stamp, DEFAULT_CAMERA))
        crowd = tuple(PersonEntry(str(p["id"]), float(p["x"]), float(p["y"]), float(p["theta"])) for p in frame.truth.people)
        found = tuple(GroupEntry(f"g{i}", tuple(g), 0.9, (0.0, 0.0)) for i, g in enumerate(frame.truth.groups))
        grp = groups.encode(Groups("bench", seq, stamp, crowd, found, GroupModel("growl", "m", "0" * 64), 10.0))
        out.append((cam, grp))
    return out


def bench_record(payloads: list[tuple[bytes, bytes]], path: Path, compress: bool) -> tuple[float, float, int]:
    """(median ms per frame written, ms to close, file bytes)."""
    topics = RecordTopics("bench")
    recording = McapRecording(path, compress=compress)
    per_frame = []
    for cam, grp in payloads:
        t = time.perf_counter()
        for kind, key, data in (("camera", "growl/bench/camera/rgbd", cam), ("groups", "groups/bench", grp)):
            for record in product_records(kind, data, key, topics):
                recording.write(record, time.time_ns())
        per_frame.append((time.perf_counter() - t) * 1e3)
    t = time.perf_counter()
    recording.close()
    return statistics.median(per_frame), (time.perf_counter() - t) * 1e3, path.stat().st_size


def bench_play(path: Path) -> tuple[float, int]:
    """(median ms per played frame: read + pair + convert + camera payload, frames)."""
    per_frame = []
    with BagSource(path, BagOptions(robot="bench")) as source:
        t = time.perf_counter()
        for played in source.frames():
            frame_payload(played)
            per_frame.append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
    return statistics.median(per_frame), len(per_frame)


def bench_pipeline(seconds: float, work: Path) -> None:
    from common.runtime.local_pipeline import LocalPipeline

    p = LocalPipeline(work / "logs", prefix="bench")
    out = work / "run.mcap"
    services = (
        ("detector", "-m", "services.detector", "--backend", "depth"),
        ("orientation", "-m", "services.orientation"),
        ("grouper", "-m", "services.grouper", "--method", "growl"),
    )
    try:
        p.start_router()
        for name, *args in services:
            p.start(name, *args)
        p.wait_services({s[0] for s in services}, 120)
        p.start("record", "-m", "services.sources", "record", "--out", str(out))
        while "recording " not in p.log_text("record"):
            time.sleep(0.1)
        demo = p.start("demo", "-m", "services.sources", "demo", "--rate", str(RATE_HZ), "--duration", str(seconds))
        demo.wait(seconds + 60)
        time.sleep(1.0)  # the last groups reach the recorder
        p.stop("record")
        recorded = p.log_text("record").strip().splitlines()[-1]
        for name, *_ in services:
            p.stop(name)
        for name, *args in services:
            p.start(name, *args)
        p.wait_services({s[0] for s in services}, 120)
        bag = p.start("bag", "-m", "services.sources", "bag", str(out), "--rate", "max")
        bag.wait(600)
        played = p.log_text("bag").strip().splitlines()[-1]
        warnings = [line for line in p.log_text("bag", tail=100_000).splitlines() if " WARNING " in line]
    finally:
        p.stop_all()
    span_s, frames = camera_span(out, p.keys.robot)
    print(f"pipeline, demo at {RATE_HZ:g} fps for {seconds:g} s:")
    print(f"  record: {recorded}")
    print(
        f"  {out.stat().st_size / 1e6 / span_s:.2f} MB per second of camera stamps ({frames} frames over {span_s:.1f} s, "
        f"{frames / span_s:.1f} fps sent by the demo; zstd chunks)"
    )
    print(f"  replay --rate max: {played}")
    for line in warnings:
        print(f"    {line}")


def _image(reader: Any, raw: bytes, typename: str) -> Any:
    return reader.deserialize(raw, typename)


def camera_span(path: Path, robot: str) -> tuple[float, int]:
    """(seconds of camera time: first to last capture stamp plus one mean frame step, frames)."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        depth = [c for c in reader.connections if c.topic == RecordTopics(robot).depth]
        stamps = [stamp_ns_of(_image(reader, raw, c.msgtype).header.stamp) for c, _, raw in reader.messages(depth)]
    return (stamps[-1] - stamps[0]) / 1e9 * len(stamps) / max(1, len(stamps) - 1), len(stamps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--pipeline", type=float, default=None, metavar="S", help="also record S s of the running pipeline")
    args = parser.parse_args()
    payloads = demo_payloads(args.frames)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        print(f"offline, {args.frames} demo frames 640x480 (+ a groups payload each):")
        for compress in (True, False):
            path = work / f"run-{'zstd' if compress else 'none'}.mcap"
            write_ms, close_ms, size = bench_record(payloads, path, compress)
            play_ms, n = bench_play(path)
            per_frame = size / args.frames
            print(
                f"  {'zstd' if compress else 'none'}: record {write_ms:.1f} ms/frame (median; close {close_ms:.0f} ms), "
                f"{per_frame / 1e3:.0f} kB/frame = {per_frame * RATE_HZ / 1e6:.2f} MB/s at {RATE_HZ:g} fps; "
                f"play {play_ms:.1f} ms/frame (median, {n} frames) = {1e3 / play_ms:.0f} frames/s"
            )
        if args.pipeline:
            bench_pipeline(args.pipeline, work)


if __name__ == "__main__":
    main()
