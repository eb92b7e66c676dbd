"""End-to-end benchmark of the running system: camera frame -> groups over Zenoh.

    python -m benchmarks.bench_pipeline [--rate 10] [--duration 20] [--backend depth] [--json out.json]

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
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from common.camera import DEFAULT_CAMERA
from common.group_metric import score_frames
from common.health import service_infos
from common.messages import ENCODINGS, camera_frame, groups
from common.messages.camera_frame import CameraFrame, FrameTruth
from common.messages.groups import Groups
from common.runtime.inbox import Inbox
from common.runtime.local_pipeline import SERVICES, LocalPipeline
from common.truth_match import relabel
from services.sources.demo_camera import DemoFrame, DemoScenario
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


def render_frames(n_scenes: int, seed: int) -> list[DemoFrame]:
    """One frame per scene (each scene re-used for ``hold`` frames keeps the source cheap)."""
    scenario = DemoScenario(seed=seed, rate_hz=1.0, hold_s=1.0)
    it = scenario.frames()
    return [next(it) for _ in range(n_scenes)]


def run(rate: float, duration: float, backend: str, warmup: float, seed: int, log_dir: Path) -> dict:
    import zenoh

    frames = render_frames(12, seed)
    lp = LocalPipeline(log_dir, prefix="bench")
    received: list[tuple[int, Groups]] = []
    lock = threading.Lock()
    stop = threading.Event()
    truth_by_seq: dict[int, FrameTruth] = {}
    try:
        lp.start_router()
        lp.start("detector", "-m", "services.detector", "--backend", backend)
        lp.start("orientation", "-m", "services.orientation")
        lp.start("grouper", "-m", "services.grouper", "--method", "growl")
        lp.wait_services(set(SERVICES), 120)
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
        wait_for_subscriber(pub, 10, stop)
        pids = {name: lp.procs[name].pid for name in (*SERVICES, "router")}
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
            msg = CameraFrame(lp.keys.robot, seq, time.time_ns(), DEFAULT_CAMERA.to_dict(), f.depth_mm, f.rgb, "bench", f.truth)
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
    finally:
        stop.set()
        lp.stop_all()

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
                ("camera -> detector (transport)", d.received_ns - g.stamp_ns),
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
    return {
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
        "source_encode_ms_p50": round(pct(encode_ms, 50), 2),
        "setti_f1_T2/3": round(score.f1, 3),
        "models": {
            n: i.model.get("id") + (f" sha256 {i.model['sha256'][:12]}" if i.model.get("sha256") else "")
            for n, i in infos.items()
        },
    }


def print_report(r: dict) -> None:
    print(f"pipeline at {r['rate_hz']} fps, {r['resolution']}, detector backend {r['backend']}, {r['duration_s']} s measured")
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
    print("  CPU (cores) and peak RSS (MB) per process:")
    for k in r["cpu_cores"]:
        print(f"    {k:12s} {r['cpu_cores'][k]:6.3f} cores  {r['peak_rss_mb'][k]:7.1f} MB")
    print(f"  Setti F1@2/3 vs synthetic truth {r['setti_f1_T2/3']}; models {r['models']}")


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
        f"`{runs[0]['command']}`; medians of the run (p50) and 95th percentiles. F1 here is over the 12",
        "distinct pre-rendered frames the benchmark cycles through (a speed run, not an accuracy run; the",
        "integration test scores 100 distinct frames).",
        "",
        "| rate (fps) | backend | groups/s | latency p50 / p95 (ms) | latency growth (ms) | dropped (det/ori/grp) | F1@2/3 |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        d = r["dropped"]
        lines.append(
            f"| {r['rate_hz']} | {r['backend']} | {r['groups_per_s']} | {r['latency_ms']['p50']} / {r['latency_ms']['p95']} | "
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
    parser.add_argument("--note", default="", help="a remark saved with the runs (e.g. what else loaded the machine)")
    parser.add_argument(
        "--save", action="store_true", help=f"write the runs to {RESULT_FILE.relative_to(RESULT_FILE.parents[2])}"
    )
    args = parser.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as tmp:
        for rate in args.rate:
            r = run(rate, args.duration, args.backend, args.warmup, args.seed, Path(tmp) / f"rate{rate:g}")
            r["command"] = "python -m benchmarks.bench_pipeline " + shlex.join(sys.argv[1:] if argv is None else argv)
            r["note"] = args.note
            print_report(r)
            runs.append(r)
    if args.save:
        RESULT_FILE.parent.mkdir(exist_ok=True)
        RESULT_FILE.write_text(json.dumps(runs, indent=1) + "\n")
        print(f"wrote {RESULT_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
