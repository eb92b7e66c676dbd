"""Fuzz the running services over Zenoh: >= 10,000 malformed payloads per input key.

    python -m benchmarks.bench_fuzz [--per-key 10000] [--fuzz-rate 100] [--save]

Starts a Python router and the three services as separate processes (``LocalPipeline``: a free
loopback port, a private namespace), publishes valid 640x480 synthetic RGB-D frames of one static
scene at 10 fps throughout, and while they flow sends ``--per-key`` malformed payloads on each of
the camera, detections and people keys (``benchmarks/fuzz_payloads.py``: wrong types, huge/NaN
numbers, deleted fields, wrong versions, corrupted and truncated bytes, oversized lists, deep
nesting, tiny-map floods, PNG/JPEG bombs, and issue 15's own cases) at ``--fuzz-rate`` per key
and second. Fuzzed detections carry the seq of the newest valid frame, so they reach the
orientation step joined with a real depth frame; fuzzed camera frames are 64x48.

Reports:

* crashes: services that exited or restarted (their incarnation changed) during the run;
* stalls: the longest gap between two groups payloads while fuzzing and after, and the longest
  time any payload spent inside each service (from the groups payloads' traces);
* peak RSS (VmHWM) per service process and the router;
* the services' counters (received / rejected / processed / dropped);
* rejection time of every oversized payload (one a ``LimitError`` refuses) by the decoder the
  service runs on it, median and max, in this process; and put-to-counted over Zenoh for a sample
  sent one at a time (the service's ``rejected`` counter, read by its info queryable: an upper bound);
* whether the groups after the fuzz are the scene's true groups (boxes matched to the truth by IoU)
  and the same as before it.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import shlex
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.bench_pipeline import proc_peak_mb
from benchmarks.fuzz_payloads import KEYS, Mutator
from common.camera import DEFAULT_CAMERA
from common.detection import Detection
from common.messages import ENCODINGS, MessageError, camera_frame, detections, groups, people, service_info
from common.messages.camera_frame import CameraFrame, FrameTruth
from common.messages.codec import LimitError
from common.messages.detections import Detections
from common.messages.people import People, PersonEntry
from common.runtime.inbox import Inbox
from common.runtime.local_pipeline import SERVICES, LocalPipeline
from common.truth_match import relabel
from services.sources.demo_camera import DemoScenario
from services.sources.pacing import Pacer, wait_for_subscriber

RESULT_FILE = Path(__file__).resolve().parent / "results" / "fuzz_runs.json"
DECODERS: dict[str, Callable[[bytes], object]] = {
    "camera": camera_frame.decode,
    "detections": detections.decode,
    "people": people.decode,
}


def templates(robot: str, demo: Any) -> dict[str, bytes]:
    """One valid payload per key to mutate: a 64x48 camera frame (cheap to process when a mutation
    still decodes), two of the demo frame's boxes, the demo frame's people."""
    small = DEFAULT_CAMERA.to_dict() | {"width": 64, "height": 48, "cx": 31.5, "cy": 23.5, "fx": 52.5, "fy": 52.5}
    depth = demo.depth_mm[::10, ::10].copy()
    rgb = demo.rgb[::10, ::10].copy()
    truth = FrameTruth(
        boxes={"a": (1.0, 2.0, 10.0, 40.0)}, groups=(("a", "b"),), people=({"id": "a", "x": 2.0, "y": 0.5, "theta": 1.0},)
    )
    frame = CameraFrame(robot, 1, 1, small, depth, rgb, "fuzz", truth)
    boxes = tuple(Detection(tuple(map(float, b)), 0.9, None) for b in list(demo.truth.boxes.values())[:2])  # type: ignore[arg-type]
    ppl = tuple(PersonEntry(str(p["id"]), float(p["x"]), float(p["y"]), float(p["theta"])) for p in demo.truth.people)
    return {
        "camera": camera_frame.encode(frame, depth_format="png"),
        "detections": detections.encode(Detections(robot, 1, 1, DEFAULT_CAMERA.to_dict(), boxes)),
        "people": people.encode(People(robot, 1, 1, ppl, source="fuzz")),
    }


def decode_times(payloads: list[tuple[str, str, bytes]]) -> list[tuple[str, str, float]]:
    """(key, category, ms) for each oversized payload (one a ``LimitError`` refuses): the time the
    service's decoder takes to refuse it."""
    out = []
    for key, category, data in payloads:
        decode = DECODERS[key]
        times = []
        for _ in range(3):  # the median of three: one preemption of this process is not the decoder's time
            t0 = time.perf_counter()
            try:
                decode(data)
            except LimitError:
                times.append((time.perf_counter() - t0) * 1e3)
            except MessageError:
                break
        if times:
            out.append((key, category, statistics.median(times)))
    return out


def step_at_limits(demo: Any, repeats: int = 5) -> dict[str, float]:
    """Median ms of the detector's decode and step (depth backend) on a noisy frame at the image
    limit (raw depth and RGB, ``LIMITS.image_pixels`` square), of the orientation step on
    ``LIMITS.detections`` boxes and of the grouper step on ``LIMITS.people`` people (one thread
    each, as the services run): the longest one payload within the limits keeps each service busy."""
    import numpy as np
    import torch

    from common.messages.limits import LIMITS
    from services.detector.backends import make_backend
    from services.detector.step_payload import DetectorStep
    from services.grouper.service import default_method, load_method
    from services.grouper.step_payload import GrouperStep
    from services.orientation.orientation_model import OrientationModel
    from services.orientation.step_payload import OrientationStep

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    camera = DEFAULT_CAMERA.to_dict()
    boxes = []
    for _ in range(LIMITS.detections):
        x, y = float(rng.uniform(0, 560)), float(rng.uniform(0, 200))
        boxes.append(Detection((x, y, x + 80.0, y + 260.0), 0.9, None))
    orientation = OrientationStep(OrientationModel.load(None))
    method = default_method()
    grouper = GrouperStep(method, load_method(method, {}, None), "bench")
    spread = [PersonEntry(f"p{i}", float(rng.uniform(0, 30)), float(rng.uniform(0, 30)), 0.0) for i in range(LIMITS.people)]
    side = int(LIMITS.image_pixels**0.5)
    big_camera = camera | {"width": side, "height": side, "cx": side / 2 - 0.5, "cy": side / 2 - 0.5, "fx": 1680.0, "fy": 1680.0}
    big_depth = rng.integers(500, 7000, (side, side)).astype(np.uint16)
    big_rgb = rng.integers(0, 255, (side, side, 3)).astype(np.uint8)
    big = camera_frame.encode(CameraFrame("r", 1, 1, big_camera, big_depth, big_rgb, "bench"), rgb_format="raw")
    detector = DetectorStep(make_backend("depth"))
    ori_ms, grp_ms, det_ms = [], [], []
    for k in range(repeats + 1):
        stamp = 10**18 + k * 10**8
        dets = Detections("r", k, stamp, camera, tuple(boxes))
        t0 = time.perf_counter()
        orientation(dets, CameraFrame("r", k, stamp, camera, demo.depth_mm), 0)
        t1 = time.perf_counter()
        grouper(People("r", k, stamp, tuple(spread)), 0)
        t2 = time.perf_counter()
        detector(camera_frame.decode(big, with_rgb=detector.needs_rgb), 0)
        t3 = time.perf_counter()
        if k:  # the first call warms up
            ori_ms.append((t1 - t0) * 1e3)
            grp_ms.append((t2 - t1) * 1e3)
            det_ms.append((t3 - t2) * 1e3)
    return {
        f"detector (depth), {side}x{side} frame of {len(big) / 2**20:.0f} MiB": round(statistics.median(det_ms), 1),
        f"orientation, {LIMITS.detections} boxes": round(statistics.median(ori_ms), 1),
        f"grouper ({method}), {LIMITS.people} people": round(statistics.median(grp_ms), 1),
    }


def _rejected(session: Any, keys: Any, service: str) -> int | None:
    for reply in session.get(keys.info(service), timeout=2.0):
        if reply.ok is not None:
            return service_info.decode(reply.ok.payload.to_bytes()).counters["rejected"]
    return None


def run(per_key: int, fuzz_rate: float, seed: int, log_dir: Path, e2e_sample: int = 30) -> dict:
    import zenoh

    load_start = round(os.getloadavg()[0], 1)
    demo = next(DemoScenario(seed=seed, rate_hz=10.0, hold_s=1000.0).frames())
    truth_groups = sorted(sorted(g) for g in demo.truth.groups)
    lp = LocalPipeline(log_dir, prefix="fuzz")
    stop = threading.Event()
    received: list[tuple[int, list[list[str]], dict[str, float]]] = []
    lock = threading.Lock()
    latest = {"seq": 0, "stamp": 0}
    sent = dict.fromkeys(KEYS, 0)
    categories: dict[str, dict[str, int]] = {k: {} for k in KEYS}
    all_sent: list[tuple[str, str, bytes]] = []
    valid_stop = threading.Event()
    try:
        lp.start_router()
        lp.start("detector", "-m", "services.detector", "--backend", "depth")
        lp.start("orientation", "-m", "services.orientation")
        lp.start("grouper", "-m", "services.grouper", "--method", "growl")
        lp.wait_services(set(SERVICES), 180)
        session = lp.session
        assert session is not None
        pids = {name: lp.procs[name].pid for name in (*SERVICES, "router")}
        incarnations = {n: i.incarnation for n, i in _infos(lp).items()}
        inbox = Inbox()
        sub = session.declare_subscriber(lp.keys.groups, inbox.add(lp.keys.groups, 512))

        def collect() -> None:
            while not stop.is_set():
                for item in inbox.wait(0.2):
                    try:
                        g = groups.decode(item.data)
                    except MessageError:
                        continue
                    found = relabel(g.member_groups(), {p.id: p.box for p in g.people}, demo.truth.boxes)
                    inside = {s.service: (s.published_ns - s.received_ns) / 1e6 for s in g.trace}
                    with lock:
                        received.append((item.received_ns, sorted(sorted(x) for x in found), inside))

        def publisher(key: str) -> Any:
            expr = {"camera": lp.keys.camera_frame, "detections": lp.keys.detections, "people": lp.keys.people}[key]
            schema = {"camera": camera_frame.SCHEMA, "detections": detections.SCHEMA, "people": people.SCHEMA}[key]
            return session.declare_publisher(expr, encoding=zenoh.Encoding(ENCODINGS[schema]))

        def valid_source() -> None:
            pub = publisher("camera")
            wait_for_subscriber(pub, 10, stop)
            pacer = Pacer(10.0, stop)
            seq = 0
            while not stop.is_set() and not valid_stop.is_set():
                seq += 1
                stamp = time.time_ns()
                msg = CameraFrame(
                    lp.keys.robot, seq, stamp, DEFAULT_CAMERA.to_dict(), demo.depth_mm, demo.rgb, "bench", demo.truth
                )
                pub.put(camera_frame.encode(msg))
                latest.update(seq=seq, stamp=stamp)
                pacer.wait()

        def fuzzer(key: str, template: bytes) -> None:
            pub = publisher(key)
            mutator = Mutator(template, key, seed=seed + KEYS.index(key))
            it = iter(mutator)
            pacer = Pacer(fuzz_rate, stop)
            for _ in range(per_key):
                if key == "detections":  # joined with the newest valid depth frame
                    mutator.obj["seq"] = latest["seq"]
                    mutator.set_stamp(latest["stamp"])
                else:
                    mutator.set_stamp(time.time_ns() - 10**9)
                category, data = next(it)
                pub.put(data)
                sent[key] += 1
                categories[key][category] = categories[key].get(category, 0) + 1
                all_sent.append((key, category, data))
                if not pacer.wait():
                    break

        threads = [threading.Thread(target=collect, daemon=True), threading.Thread(target=valid_source, daemon=True)]
        for t in threads:
            t.start()
        time.sleep(8.0)  # warm-up and the groups before the fuzz
        t_fuzz = time.time_ns()
        fuzzers = [threading.Thread(target=fuzzer, args=(k, v), daemon=True) for k, v in templates(lp.keys.robot, demo).items()]
        for t in fuzzers:
            t.start()
        for t in fuzzers:
            t.join()
        t_end = time.time_ns()
        time.sleep(8.0)  # the groups after
        t_after = time.time_ns()

        # put-to-counted over Zenoh for oversized payloads sent one at a time to the grouper, with
        # the valid source stopped (a newer valid payload in the same queue would drop it undecoded)
        valid_stop.set()
        time.sleep(1.0)
        e2e_ms: list[float] = []
        pub_people = publisher("people")
        big = Mutator(templates(lp.keys.robot, demo)["people"], "people", seed=seed)
        kinds = [big.grown(n) for n in (300, 1000, 3000, 10_000)]
        sample = [("people", kinds[i % len(kinds)]) for i in range(e2e_sample)]
        for _key, data in sample:
            before = _rejected(session, lp.keys, "grouper")
            t0 = time.perf_counter()
            pub_people.put(data)
            while True:
                now = _rejected(session, lp.keys, "grouper")
                if now is not None and before is not None and now > before:
                    e2e_ms.append((time.perf_counter() - t0) * 1e3)
                    break
                if time.perf_counter() - t0 > 5:
                    e2e_ms.append(float("inf"))
                    break
        stop.set()
        peak = {n: proc_peak_mb(pid) for n, pid in pids.items()}
        alive = {n: lp.procs[n].poll() is None for n in (*SERVICES, "router")}
        infos = _infos(lp)
        restarted = {n: infos[n].incarnation != incarnations.get(n) if n in infos else True for n in SERVICES}
        sub.undeclare()
    finally:
        stop.set()
        lp.stop_all()

    with lock:
        got = list(received)
    gaps_fuzz = _max_gap([r for r, _, _ in got if t_fuzz <= r <= t_end], t_fuzz, t_end)
    gaps_after = _max_gap([r for r, _, _ in got if t_end <= r <= t_after], t_end, t_after)
    before_groups = [g for r, g, _ in got if t_fuzz - 4 * 10**9 <= r < t_fuzz]
    baseline = statistics.mode(json.dumps(g) for g in before_groups) if before_groups else None
    after_groups = [g for r, g, _ in got if t_after - 3 * 10**9 <= r <= t_after]
    inside_max: dict[str, float] = {}
    for _, _, inside in got:
        for s, ms in inside.items():
            inside_max[s] = max(inside_max.get(s, 0.0), ms)
    timed = decode_times(all_sent)
    at_limits = step_at_limits(demo)
    reject_ms = [ms for _, _, ms in timed]
    slowest = max(timed, key=lambda t: t[2]) if timed else None
    gaps = _gaps([r for r, _, _ in got if t_fuzz <= r <= t_after], t_fuzz, t_after)
    return {
        "per_key": per_key,
        "load_average_1min": {"start": load_start, "end": round(os.getloadavg()[0], 1)},
        "cpu_cores": os.cpu_count(),
        "step_at_limits_ms": at_limits,
        "fuzz_rate_per_key": fuzz_rate,
        "sent": sent,
        "categories": categories,
        "fuzz_s": round((t_end - t_fuzz) / 1e9, 1),
        "crashed": sorted(n for n, ok in alive.items() if not ok),
        "restarted": sorted(n for n, r in restarted.items() if r),
        "max_gap_between_groups_s": {"fuzz": round(gaps_fuzz, 3), "after": round(gaps_after, 3)},
        "max_time_inside_service_ms": {k: round(v, 1) for k, v in sorted(inside_max.items())},
        "peak_rss_mb": {k: round(v, 1) for k, v in peak.items()},
        "counters": {n: dict(i.counters) for n, i in infos.items()},
        "oversized_decoder_reject_ms": {
            "n": len(reject_ms),
            "median": round(statistics.median(reject_ms), 3) if reject_ms else None,
            "max": round(max(reject_ms), 3) if reject_ms else None,
            "slowest": None if slowest is None else f"{slowest[0]}: {slowest[1]}",
            "over_50ms": sum(ms > 50 for ms in reject_ms),
        },
        "gaps_over_1s": [(round((a - t_fuzz) / 1e9, 1), round(d, 3)) for a, d in gaps if d > 1.0],
        "oversized_zenoh_put_to_counted_ms": {
            "n": len(e2e_ms),
            "median": round(statistics.median(e2e_ms), 2) if e2e_ms else None,
            "max": round(max(e2e_ms), 2) if e2e_ms else None,
        },
        "truth_groups": truth_groups,
        "groups_before": None if baseline is None else json.loads(baseline),
        "groups_before_stable": sum(json.dumps(g) == baseline for g in before_groups) / max(1, len(before_groups)),
        "groups_after_payloads": len(after_groups),
        "groups_after_as_before": bool(after_groups) and all(json.dumps(g) == baseline for g in after_groups),
        "groups_after_as_truth": bool(after_groups) and all(g == truth_groups for g in after_groups),
    }


def _infos(lp: LocalPipeline) -> dict[str, Any]:
    from common.health import service_infos

    return {n: i for n, i in service_infos(lp.session, lp.keys).items() if not isinstance(i, dict)}


def _gaps(stamps_ns: list[int], start_ns: int, end_ns: int) -> list[tuple[int, float]]:
    """(start ns, seconds) of every interval without a groups payload between ``start_ns`` and ``end_ns``."""
    points = [start_ns, *sorted(stamps_ns), end_ns]
    return [(a, (b - a) / 1e9) for a, b in itertools.pairwise(points)]


def _max_gap(stamps_ns: list[int], start_ns: int, end_ns: int) -> float:
    """The longest time in seconds without a groups payload between ``start_ns`` and ``end_ns``."""
    return max(d for _, d in _gaps(stamps_ns, start_ns, end_ns))


def print_report(r: dict) -> None:
    print(f"fuzz over Zenoh: {r['sent']} malformed payloads per key in {r['fuzz_s']} s ({r['fuzz_rate_per_key']}/s per key)")
    for key, cats in r["categories"].items():
        print(f"  {key:10s} " + ", ".join(f"{c} {n}" for c, n in sorted(cats.items())))
    print(f"  crashed: {r['crashed'] or 'none'}; restarted: {r['restarted'] or 'none'}")
    print(
        f"  longest gap between groups payloads: {r['max_gap_between_groups_s']['fuzz']} s while fuzzing, "
        f"{r['max_gap_between_groups_s']['after']} s after"
    )
    print(f"  longest time inside a service (ms): {r['max_time_inside_service_ms']}")
    print(f"  peak RSS (MB): {r['peak_rss_mb']}")
    print(f"  one step at the limits, in this process (median ms): {r['step_at_limits_ms']}")
    load = r["load_average_1min"]
    print(f"  load average (1 min) at start / end: {load['start']} / {load['end']} on {r['cpu_cores']} cores")
    for n, c in r["counters"].items():
        print(f"  {n:12s} {c}")
    d, z = r["oversized_decoder_reject_ms"], r["oversized_zenoh_put_to_counted_ms"]
    print(
        f"  oversized payloads: decoder rejects {d['n']} in median {d['median']} ms, max {d['max']} ms; "
        f"over Zenoh put -> counted ({z['n']} sent one at a time) median {z['median']} ms, max {z['max']} ms"
    )
    print(f"  gaps over 1 s (s after the fuzz began, length s): {r['gaps_over_1s'] or 'none'}")
    print(f"  slowest oversized rejection: {d['slowest']}; over 50 ms: {d['over_50ms']}")
    print(
        f"  groups: truth {r['truth_groups']}; before the fuzz {r['groups_before']} (in {r['groups_before_stable']:.0%} of the "
        f"payloads of the 4 s before); after: all {r['groups_after_payloads']} payloads of the last 3 s as before: "
        f"{r['groups_after_as_before']}, as the truth: {r['groups_after_as_truth']}"
    )


def fuzz_data() -> dict:
    """Builder of the ``fuzz`` section: the run last saved by ``--save`` (benchmarks/results/fuzz_runs.json;
    the live benchmark takes minutes and loads every core, so it is run on its own)."""
    if not RESULT_FILE.is_file():
        return {"run": None}
    run_ = json.loads(RESULT_FILE.read_text(encoding="utf-8"))
    if not isinstance(run_, dict):
        raise ValueError(f"{RESULT_FILE}: expected one run (a map), got {type(run_).__name__}")
    return {"run": run_}


def fuzz_section(data: dict) -> str:
    """The ``fuzz`` section of docs/RESULTS.md, from the saved run of :func:`fuzz_data`."""
    r = data["run"]
    title = "## Fuzz over Zenoh (malformed input on every key)"
    if r is None:
        return f"{title}\n\nNot measured yet: run `python -m benchmarks.bench_fuzz --save`."
    d, z, load = r["oversized_decoder_reject_ms"], r["oversized_zenoh_put_to_counted_ms"], r["load_average_1min"]
    gaps = r["max_gap_between_groups_s"]
    lines = [
        title,
        "",
        f"Measured by `{r['command']}`: router and the three services as separate processes on the loopback,",
        "valid 640x480 frames of one static scene at 10 fps throughout, and malformed payloads",
        f"({r['fuzz_rate_per_key']:g}/s per key, {r['fuzz_s']} s) on the camera, detections and people keys",
        "(benchmarks/fuzz_payloads.py, issue 15's cases included). The machine's 1-minute load average was",
        f"{load['start']} at the start and {load['end']} at the end on {r['cpu_cores']} cores (other jobs ran beside it).",
        "",
        "| | |",
        "|---|---|",
        "| malformed payloads sent (camera / detections / people) | "
        + " / ".join(str(r["sent"][k]) for k in ("camera", "detections", "people"))
        + " |",
        f"| services crashed / restarted | {', '.join(r['crashed']) or 'none'} / {', '.join(r['restarted']) or 'none'} |",
        f"| longest gap between groups payloads, while fuzzing / after (s) | {gaps['fuzz']} / {gaps['after']} |",
        f"| gaps over 1 s (s after the start, length s) | {r['gaps_over_1s'] or 'none'} |",
        "| longest time one payload spent inside a service (ms) | "
        + ", ".join(f"{k} {v}" for k, v in r["max_time_inside_service_ms"].items())
        + " |",
        "| peak RSS (MB) | " + ", ".join(f"{k} {v}" for k, v in r["peak_rss_mb"].items()) + " |",
        f"| oversized payloads: decoder rejection, median / max (ms) | {d['median']} / {d['max']} ({d['n']} payloads; "
        f"slowest: {d['slowest']}; over 50 ms: {d['over_50ms']}) |",
        f"| oversized, over Zenoh: put to counted, median / max (ms) | {z['median']} / {z['max']} "
        f"({z['n']} sent one at a time) |",
        "| one step at the limits, median (ms) | " + ", ".join(f"{k}: {v}" for k, v in r["step_at_limits_ms"].items()) + " |",
        f"| groups after the fuzz as before it (last 3 s, {r['groups_after_payloads']} payloads) "
        f"| {r['groups_after_as_before']} |",
        "",
        "Counters at the end (received / rejected / processed / dropped / unmatched):",
        "",
    ]
    for n, c in sorted(r["counters"].items()):
        lines.append(f"* {n}: {c['received']} / {c['rejected']} / {c['processed']} / {c['dropped']} / {c['unmatched']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_fuzz", description=__doc__.splitlines()[0])
    parser.add_argument("--per-key", type=int, default=10_000, help="malformed payloads per input key (default %(default)s)")
    parser.add_argument("--fuzz-rate", type=float, default=100.0, help="payloads per second per key (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--save", action="store_true", help=f"write the run to {RESULT_FILE.relative_to(RESULT_FILE.parents[2])}")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-fuzz-") as tmp:
        r = run(args.per_key, args.fuzz_rate, args.seed, Path(tmp))
    r["command"] = "python -m benchmarks.bench_fuzz " + shlex.join(sys.argv[1:] if argv is None else argv)
    print_report(r)
    if args.save:
        RESULT_FILE.parent.mkdir(exist_ok=True)
        RESULT_FILE.write_text(json.dumps(r, indent=1) + "\n")
        print(f"wrote {RESULT_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
