"""End-to-end benchmark of the running system: camera frame -> groups over Zenoh.

    python -m benchmarks.bench_pipeline [--rate 10] [--duration 20] [--backend depth] [--ros-camera] [--save]

Starts a Python router and the three services as separate processes (as deploy/start.sh does, on
a free loopback port and a private namespace), then publishes pre-rendered 640x480 synthetic RGB-D
frames (JPEG colour + raw depth, with ground truth) at ``--rate`` from this process, and records
every groups payload. Reports:

* latency camera -> groups (grouper publish time minus capture stamp) and camera -> client
  (arrival here), p50/p95;
* sustained rate: groups payloads per second over the run, frames dropped by latest-only queues,
  and whether the latency grows (median of the last third minus median of the first third);
* per-hop overhead from the payloads' traces: transport into each service and time inside it;
* CPU per service (user+system seconds / wall seconds over the measured window, 1.0 = one core)
  and peak resident memory (VmHWM) per service process;
* Setti F1 at T=2/3 against the synthetic truth (boxes matched by IoU >= 0.5).

``--ros-camera`` runs each rate twice: first as above, then with the frames published as a ROS 2
RGB-D driver's topics would arrive through zenoh-bridge-ros2dds (CDR ``sensor_msgs/Image`` 16UC1
depth and rgb8 colour plus ``CameraInfo``, stamped at capture) into a ``ros-camera`` process
(``python -m services.sources ros-camera``), which publishes the camera frames. The latency then
includes the ROS input (the CDR hop, pairing, conversion and the camera frame encode); the extra
hop "ROS topics -> camera frame" is the camera frame's arrival here minus its capture stamp, and
the report ends with the difference to the direct run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import shlex
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from common.camera import DEFAULT_CAMERA
from common.group_metric import score_frames
from common.health import service_infos
from common.messages import ENCODINGS, camera_frame, groups
from common.messages.camera_frame import CameraFrame, FrameTruth
from common.messages.groups import Groups
from common.ros.images import array_to_image, camera_info
from common.ros.types import cdr_encoding, serialize
from common.runtime.inbox import Inbox
from common.runtime.local_pipeline import SERVICES, LocalPipeline
from common.truth_match import relabel
from services.sources.demo_camera import DemoFrame, DemoWorld
from services.sources.pacing import Pacer, wait_for_subscriber

# the run store (the ``pipeline`` section's own JSON, benchmarks/results/pipeline.json, is built from it)
RESULT_FILE = Path(__file__).resolve().parent / "results" / "pipeline_runs.json"


def proc_cpu_s(pid: int) -> float:
    """user + system CPU seconds of a process (/proc/<pid>/stat fields 14 and 15)."""
    import os

    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def proc_peak_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def render_frames(n_frames: int, seed: int) -> list[DemoFrame]:
    """``n_frames`` consecutive frames (10 fps of world time) of the continuous demo world, rendered
    once and cycled: a stream the trackers can follow, as the demo camera's is. Independent frames
    (one scene each) would never let a group track be confirmed, so every F1 would read as 0."""
    return list(itertools.islice(DemoWorld(seed=seed, rate_hz=10.0).frames(), n_frames))


ROS_CAMERA = "ros-camera"
FRAMES = 100  # 10 s of the continuous world, cycled
DIRECT_FIRST_HOP = "camera -> detector (transport)"
ROS_FIRST_HOP = "ROS topics -> detector (via ros-camera)"
ROS_TYPES = {"depth": "sensor_msgs/msg/Image", "color": "sensor_msgs/msg/Image", "info": "sensor_msgs/msg/CameraInfo"}


def ros_topics(namespace: str) -> dict[str, str]:
    """The bridged keys of the benchmark's ROS 2 camera (realsense2_camera's layout, under the run's namespace)."""
    return {
        "depth": f"{namespace}/camera/camera/aligned_depth_to_color/image_raw",
        "color": f"{namespace}/camera/camera/color/image_raw",
        "info": f"{namespace}/camera/camera/aligned_depth_to_color/camera_info",
    }


def ros_samples(f: DemoFrame, stamp_ns: int) -> dict[str, bytes]:
    """The CDR samples a RealSense driver would publish for one frame (depth 16UC1 registered to rgb8 colour)."""
    return {
        "info": serialize(camera_info(DEFAULT_CAMERA.to_dict(), stamp_ns, "camera_color_optical_frame")),
        "color": serialize(array_to_image(f.rgb, "rgb8", stamp_ns, "camera_color_optical_frame")),
        "depth": serialize(array_to_image(f.depth_mm, "16UC1", stamp_ns, "camera_color_optical_frame")),
    }


def run(rate: float, duration: float, backend: str, warmup: float, seed: int, log_dir: Path, ros_camera: bool = False) -> dict:
    import zenoh

    if ros_camera and backend == "truth":
        raise ValueError("bench_pipeline --ros-camera: ROS images carry no ground truth; use a real detector backend (depth)")
    frames = render_frames(FRAMES, seed)
    lp = LocalPipeline(log_dir, prefix="bench")
    received: list[tuple[int, Groups]] = []
    lock = threading.Lock()
    stop = threading.Event()
    truth_by_seq: dict[int, FrameTruth] = {}
    truth_by_stamp: dict[int, FrameTruth] = {}  # the ROS path: ros-camera numbers the frames itself
    camera_arrivals: list[tuple[int, int]] = []  # (arrival ns here, capture stamp) of ros-camera's frames
    services = (*SERVICES, ROS_CAMERA) if ros_camera else SERVICES
    try:
        lp.start_router()
        lp.start("detector", "-m", "services.detector", "--backend", backend)
        lp.start("orientation", "-m", "services.orientation")
        lp.start("grouper", "-m", "services.grouper", "--method", "growl")
        if ros_camera:
            topics = ros_topics(lp.keys.namespace)
            lp.start(
                ROS_CAMERA,
                *("-m", "services.sources", "ros-camera", "--depth-topic", topics["depth"], "--colour-topic", topics["color"]),
                *("--info-topic", topics["info"], "--camera-height", str(DEFAULT_CAMERA.height_m)),
                *("--camera-pitch", str(DEFAULT_CAMERA.pitch_rad)),
            )
        lp.wait_services(set(services), 120)
        session = lp.session
        if session is None:
            raise RuntimeError("bench_pipeline: LocalPipeline.start_router() left no client session open")
        inbox = Inbox()
        sub = session.declare_subscriber(lp.keys.groups, inbox.add(lp.keys.groups, 256))

        def collect() -> None:
            while not stop.is_set():
                for item in inbox.wait(0.2):
                    with lock:
                        received.append((item.received_ns, groups.decode(item.data)))

        collector = threading.Thread(target=collect, daemon=True)
        collector.start()
        pub = session.declare_publisher(
            lp.keys.camera_frame,
            encoding=zenoh.Encoding(ENCODINGS[camera_frame.SCHEMA]),
            congestion_control=zenoh.CongestionControl.DROP,
        )
        ros_pubs: dict[str, Any] = {}
        camera_sub = None
        if ros_camera:
            ros_pubs = {
                name: session.declare_publisher(
                    key, encoding=zenoh.Encoding(cdr_encoding(ROS_TYPES[name])), congestion_control=zenoh.CongestionControl.DROP
                )
                for name, key in ros_topics(lp.keys.namespace).items()
            }
            for ros_pub in ros_pubs.values():
                wait_for_subscriber(ros_pub, 10, stop)

            def on_camera_frame(sample: Any) -> None:
                arrived = time.time_ns()
                stamp = camera_frame.decode(sample.payload.to_bytes(), with_rgb=False).stamp_ns
                with lock:
                    camera_arrivals.append((arrived, stamp))

            camera_sub = session.declare_subscriber(lp.keys.camera_frame, on_camera_frame)
        else:
            wait_for_subscriber(pub, 10, stop)
        pids = {name: lp.procs[name].pid for name in (*services, "router")}
        pacer = Pacer(rate, stop)
        seq = 0
        t_start = time.monotonic()
        cpu0: dict[str, float] | None = None
        wall0: float | None = None
        first_measured_seq = 0
        encode_ms: list[float] = []
        while time.monotonic() - t_start < warmup + duration:
            if cpu0 is None and time.monotonic() - t_start >= warmup:
                cpu0 = {n: proc_cpu_s(pid) for n, pid in pids.items()}
                wall0 = time.monotonic()
                first_measured_seq = seq
            f = frames[seq % len(frames)]
            t0 = time.perf_counter()
            stamp = time.time_ns()
            if ros_camera:
                for name, data in ros_samples(f, stamp).items():
                    ros_pubs[name].put(data)
                truth_by_stamp[stamp] = f.truth
            else:
                msg = CameraFrame(lp.keys.robot, seq, stamp, DEFAULT_CAMERA.to_dict(), f.depth_mm, f.rgb, "bench", f.truth)
                pub.put(camera_frame.encode(msg))
            encode_ms.append((time.perf_counter() - t0) * 1e3)
            truth_by_seq[seq] = f.truth
            seq += 1
            pacer.wait()
        if cpu0 is None or wall0 is None:
            raise RuntimeError(f"bench_pipeline: no frame was sent after the {warmup} s warm-up (measured duration {duration} s)")
        wall = time.monotonic() - wall0
        cpu = {n: (proc_cpu_s(pid) - cpu0[n]) / wall for n, pid in pids.items()}
        peak = {n: proc_peak_mb(pid) for n, pid in pids.items()}
        last_seq = seq - 1
        time.sleep(0.5)  # let the last frames drain
        stop.set()
        collector.join(2)
        infos = service_infos(session, lp.keys)
        sub.undeclare()
        pub.undeclare()
        if camera_sub is not None:
            camera_sub.undeclare()
        for ros_pub in ros_pubs.values():
            ros_pub.undeclare()
    finally:
        stop.set()
        lp.stop_all()

    if ros_camera:  # ros-camera numbers its frames from 0: match by capture stamp instead of seq
        stamps = sorted(truth_by_stamp)
        first_stamp, last_stamp = stamps[first_measured_seq], stamps[last_seq]
        with lock:
            got = [(rn, g) for rn, g in received if first_stamp <= g.stamp_ns <= last_stamp]
        truth_by_seq = {g.seq: truth_by_stamp[g.stamp_ns] for _, g in got}
    else:
        with lock:
            got = [(rn, g) for rn, g in received if first_measured_seq <= g.seq <= last_seq]
    sent = last_seq - first_measured_seq + 1
    lat = [g.latency_ms for _, g in got]
    client_lat = [(rn - g.stamp_ns) / 1e6 for rn, g in got]
    third = max(1, len(lat) // 3)
    hops: dict[str, list[float]] = {}
    for rn, g in got:
        t = {s.service: s for s in g.trace}
        if set(t) >= set(SERVICES):
            d, o, gr = t["detector"], t["orientation"], t["grouper"]
            for name, v in (
                (ROS_FIRST_HOP if ros_camera else DIRECT_FIRST_HOP, d.received_ns - g.stamp_ns),
                ("detector (decode + detect + encode)", d.published_ns - d.received_ns),
                ("detector -> orientation (transport)", o.received_ns - d.published_ns),
                ("orientation (join + CNN + place)", o.published_ns - o.received_ns),
                ("orientation -> grouper (transport)", gr.received_ns - o.published_ns),
                ("grouper (GROWL)", gr.published_ns - gr.received_ns),
                ("grouper -> client (transport)", rn - gr.published_ns),
            ):
                hops.setdefault(name, []).append(v / 1e6)
    truths = [truth_by_seq[g.seq].groups for _, g in got]
    found = [relabel(g.member_groups(), {p.id: p.box for p in g.people}, truth_by_seq[g.seq].boxes) for _, g in got]
    score = score_frames(truths, found)
    extra: dict[str, Any] = {}
    if ros_camera:
        with lock:
            ros_ms = [(arrived - stamp) / 1e6 for arrived, stamp in camera_arrivals if first_stamp <= stamp <= last_stamp]
        hops = {"ROS topics -> camera frame (ros-camera, arrival here)": ros_ms, **hops}
        extra = {"input": ROS_CAMERA, "camera_frames_received": len(ros_ms)}
    return {
        **extra,
        "rate_hz": rate,
        "duration_s": round(wall, 2),
        "backend": backend,
        "resolution": f"{DEFAULT_CAMERA.width}x{DEFAULT_CAMERA.height}",
        "frames_sent": sent,
        "groups_received": len(got),
        "groups_per_s": round(len(got) / wall, 2),
        "latency_ms": {
            "p50": round(pct(lat, 50), 1),
            "p95": round(pct(lat, 95), 1),
            "max": round(max(lat, default=float("nan")), 1),
        },
        "client_latency_ms": {"p50": round(pct(client_lat, 50), 1), "p95": round(pct(client_lat, 95), 1)},
        "latency_growth_ms": round(statistics.median(lat[-third:]) - statistics.median(lat[:third]), 1) if lat else None,
        "hops_ms_p50": {k: round(pct(v, 50), 2) for k, v in hops.items()},
        "hops_ms_p95": {k: round(pct(v, 95), 2) for k, v in hops.items()},
        "cpu_cores": {k: round(v, 3) for k, v in cpu.items()},
        "peak_rss_mb": {k: round(v, 1) for k, v in peak.items()},
        "dropped": {n: i.counters["dropped"] for n, i in infos.items()},
        "rejected": {n: i.counters["rejected"] for n, i in infos.items()},
        "source_encode_ms_p50": round(pct(encode_ms, 50), 2),  # ROS path: CDR serialisation of the three topics
        "setti_f1_T2/3": round(score.f1, 3),
        "models": {
            n: i.model.get("id") + (f" sha256 {i.model['sha256'][:12]}" if i.model.get("sha256") else "")
            for n, i in infos.items()
        },
    }


def print_report(r: dict) -> None:
    via = ", input: ROS 2 topics (CDR) through ros-camera" if r.get("input") == ROS_CAMERA else ""
    print(
        f"pipeline at {r['rate_hz']} fps, {r['resolution']}, detector backend {r['backend']}{via}, {r['duration_s']} s measured"
    )
    print(
        f"  frames sent {r['frames_sent']}, groups received {r['groups_received']} ({r['groups_per_s']}/s), "
        f"dropped by queues {r['dropped']}"
    )
    print(
        f"  latency camera->groups p50 {r['latency_ms']['p50']} ms, p95 {r['latency_ms']['p95']} ms, "
        f"max {r['latency_ms']['max']} ms; "
        f"camera->client p50 {r['client_latency_ms']['p50']} ms; growth first->last third {r['latency_growth_ms']} ms"
    )
    print("  per hop (p50 / p95 ms):")
    for k, v in r["hops_ms_p50"].items():
        print(f"    {k:40s} {v:8.2f} / {r['hops_ms_p95'][k]:8.2f}")
    if r.get("input") == ROS_CAMERA:
        frames, serialise = r["camera_frames_received"], r["source_encode_ms_p50"]
        print(f"  camera frames from ros-camera {frames}; CDR serialisation of the topics here p50 {serialise} ms")
    print("  CPU (cores) and peak RSS (MB) per process:")
    for k in r["cpu_cores"]:
        print(f"    {k:12s} {r['cpu_cores'][k]:6.3f} cores  {r['peak_rss_mb'][k]:7.1f} MB")
    print(f"  Setti F1@2/3 vs synthetic truth {r['setti_f1_T2/3']}; models {r['models']}")


def print_comparison(direct: dict, ros: dict) -> None:
    """The latency the ROS input adds: the ROS run's p50/p95 minus the direct run's, same rate."""
    d, r = direct["latency_ms"], ros["latency_ms"]
    print(
        f"ROS 2 camera input at {ros['rate_hz']} fps: latency camera->groups p50 {d['p50']} -> {r['p50']} ms "
        f"({r['p50'] - d['p50']:+.1f} ms), p95 {d['p95']} -> {r['p95']} ms ({r['p95'] - d['p95']:+.1f} ms); "
        f"groups/s {direct['groups_per_s']} -> {ros['groups_per_s']}"
    )
    # the first hop holds all the ROS input adds; the later stages vary with the machine's load alone
    hop_d, hop_r = direct["hops_ms_p50"].get(DIRECT_FIRST_HOP), ros["hops_ms_p50"].get(ROS_FIRST_HOP)
    if hop_d is not None and hop_r is not None:
        print(f"  first hop, capture -> detector, p50: {hop_d} ms direct, {hop_r} ms via ros-camera ({hop_r - hop_d:+.2f} ms)")


def pipeline_data() -> dict:
    """Builder of the ``pipeline`` section: the runs last saved by ``--save`` (benchmarks/results/pipeline_runs.json,
    the run store; the live benchmark itself takes minutes and loads every core, so it is run on its own)."""
    if not RESULT_FILE.is_file():
        return {"runs": []}
    runs = json.loads(RESULT_FILE.read_text(encoding="utf-8"))
    if not isinstance(runs, list):
        raise ValueError(f"{RESULT_FILE}: expected a list of runs, got {type(runs).__name__}")
    return {"runs": runs}


def pipeline_section(data: dict) -> str:
    """The ``pipeline`` section of docs/RESULTS.md, from the saved runs of :func:`pipeline_data`."""
    runs = data["runs"]
    if not runs:
        return "## Pipeline (Zenoh, end to end)\n\nNot measured yet: run `python -m benchmarks.bench_pipeline --save`."
    lines = [
        "## Pipeline (Zenoh, end to end)",
        "",
        "Router + detector + orientation + grouper as separate processes on one 2-core machine shared with other",
        "jobs; 640x480 synthetic RGB-D frames (JPEG colour, raw depth) published by the benchmark. Measured by",
        f"`{runs[0]['command']}`; medians of the run (p50) and 95th percentiles. F1 here is over the",
        f"{FRAMES} consecutive pre-rendered frames of the continuous demo world (10 s) the benchmark cycles through,",
        "scored per frame on the published (confirmed) groups; each jump back to the first frame makes the",
        "trackers start again (a speed run, not an accuracy run: RESULTS section tracking scores the demo).",
        "",
        "| rate (fps) | backend | groups/s | latency p50 / p95 (ms) | latency growth (ms) | dropped (det/ori/grp) | F1@2/3 |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        d = r["dropped"]
        via = " via ros-camera" if r.get("input") == ROS_CAMERA else ""
        lines.append(
            f"| {r['rate_hz']} | {r['backend']}{via} | {r['groups_per_s']} | "
            f"{r['latency_ms']['p50']} / {r['latency_ms']['p95']} | "
            f"{r['latency_growth_ms']} | {d.get('detector')}/{d.get('orientation')}/{d.get('grouper')} | {r['setti_f1_T2/3']} |"
        )
    r = runs[0]
    lines += ["", "Models: " + ", ".join(f"{k} `{v}`" for k, v in sorted(r["models"].items())) + "."]
    if r.get("note"):
        lines += ["", r["note"]]
    lines += ["", f"Per hop at {r['rate_hz']} fps (p50 / p95 ms):", "", "| hop | p50 | p95 |", "|---|---|---|"]
    lines += [f"| {k} | {v} | {r['hops_ms_p95'][k]} |" for k, v in r["hops_ms_p50"].items()]
    lines += [
        "",
        f"CPU and peak memory per process at {r['rate_hz']} fps:",
        "",
        "| process | CPU (cores) | peak RSS (MB) |",
        "|---|---|---|",
    ]
    lines += [f"| {k} | {r['cpu_cores'][k]} | {r['peak_rss_mb'][k]} |" for k in r["cpu_cores"]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_pipeline", description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, nargs="+", default=[10.0], help="frame rates to run, one run each (default 10)")
    parser.add_argument("--duration", type=float, default=20.0, help="measured seconds per run (default %(default)s)")
    parser.add_argument("--warmup", type=float, default=3.0, help="seconds before measuring (default %(default)s)")
    parser.add_argument("--backend", default="depth", help="detector backend (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--ros-camera",
        action="store_true",
        help="after each run, the same with the frames sent as ROS 2 CDR topics through a ros-camera process",
    )
    parser.add_argument("--note", default="", help="a remark saved with the runs (e.g. what else loaded the machine)")
    parser.add_argument(
        "--save", action="store_true", help=f"write the runs to {RESULT_FILE.relative_to(RESULT_FILE.parents[2])}"
    )
    args = parser.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as tmp:
        for rate in args.rate:
            command = "python -m benchmarks.bench_pipeline " + shlex.join(sys.argv[1:] if argv is None else argv)
            r = run(rate, args.duration, args.backend, args.warmup, args.seed, Path(tmp) / f"rate{rate:g}")
            r["command"] = command
            r["note"] = args.note
            print_report(r)
            runs.append(r)
            if args.ros_camera:
                ros = run(rate, args.duration, args.backend, args.warmup, args.seed, Path(tmp) / f"ros{rate:g}", ros_camera=True)
                ros["command"] = command
                ros["note"] = args.note
                print_report(ros)
                print_comparison(r, ros)
                runs.append(ros)
    if args.save:
        RESULT_FILE.parent.mkdir(exist_ok=True)
        RESULT_FILE.write_text(json.dumps(runs, indent=1) + "\n")
        print(f"wrote {RESULT_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
