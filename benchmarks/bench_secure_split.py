"""Groups latency of the robot/laptop split over plain TCP and over the secured router, in one run.

    python -m benchmarks.bench_secure_split [--frames 150] [--rounds 2] [--rate 10] [--method growl]
    python -m benchmarks.make_results --section secure-split     # the same, into docs/RESULTS.md

Each round starts a router on 127.0.0.2 (standing for the robot's LAN address) and a real grouper
process (the laptop, client mode), then publishes people at ``--rate`` from a robot session and
receives the groups on a viewer session, both in this process, so one clock stamps both ends:
latency = groups received at the viewer minus the people payload's ``stamp_ns`` (robot -> router
-> grouper -> router -> viewer, plus the grouping itself). ``plain`` is TCP without any security;
``secure`` is TLS with mutual certificates, user/password and the role access-control policy
(``python -m common.security init``, ``--security``). Rounds alternate plain / secure so drift on
the shared machine hits both. The router's SIGTERM-to-exit time is measured at the end of each round.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path
from typing import Any

from benchmarks.results_common import machine
from common.keys import Keys
from common.messages import groups, people
from common.messages.people import People, PersonEntry
from common.runtime.local_pipeline import free_port, service_env
from common.runtime.zenoh_config import ZenohSettings, open_session
from common.security.deployment import create_deployment
from common.security.roles import GROUPER, ROBOT, ROUTER, VIEWER
from services.sources.pacing import wait_for_subscriber

HOST = "127.0.0.2"
COMMAND = "python -m benchmarks.make_results --section secure-split"
MODES = ("plain", "secure")


def scene(robot: str, seq: int, rng: random.Random) -> bytes:
    """Seven people: a face-to-face pair, a triangle and two singletons, jittered per frame."""
    base = [(1.5, 0.5, -0.3), (2.3, 0.1, 2.8), (3.0, -1.5, 0.5), (3.6, -1.0, 3.6), (3.2, -2.2, 1.6), (6.0, 3.0, 0.0)]
    base.append((0.5, -4.0, 2.0))
    ppl = tuple(
        PersonEntry(f"p{i}", x + rng.gauss(0, 0.03), y + rng.gauss(0, 0.03), th + rng.gauss(0, 0.05))
        for i, (x, y, th) in enumerate(base)
    )
    return people.encode(People(robot=robot, seq=seq, stamp_ns=time.time_ns(), people=ppl, source="bench_secure_split"))


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q * len(ordered)) - 1))]


def run_round(mode: str, folders: dict[str, Path], frames: int, rate: float, method: str, log_dir: Path) -> dict[str, Any]:
    keys = Keys(f"bench{uuid.uuid4().hex[:6]}", f"r{uuid.uuid4().hex[:6]}")
    proto = "tls" if mode == "secure" else "tcp"
    endpoint = f"{proto}/{HOST}:{free_port(HOST)}"
    env = service_env(endpoint, keys)
    env.pop("GROWL_SECURITY", None)
    env.pop("GROWL_ROUTER_SECURITY", None)

    def security(role: str) -> str | None:
        return str(folders[role]) if mode == "secure" else None

    def with_role(role: str) -> dict[str, str]:
        role_folder = security(role)
        variable = "GROWL_ROUTER_SECURITY" if role == ROUTER else "GROWL_SECURITY"
        return {**env, **({variable: role_folder} if role_folder else {})}

    router_log = log_dir / f"{mode}-{keys.namespace}-router.log"
    with router_log.open("w") as out:
        router_cmd = [sys.executable, "-m", "common.router", "--listen", endpoint]
        router = subprocess.Popen(router_cmd, env=with_role(ROUTER), stdout=out, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 30
    while "router listening" not in router_log.read_text():
        if router.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"{mode} router did not start:\n{router_log.read_text()}")
        time.sleep(0.05)
    grouper_log = log_dir / f"{mode}-{keys.namespace}-grouper.log"
    with grouper_log.open("w") as out:
        grouper = subprocess.Popen(
            [sys.executable, "-m", "services.grouper", "--method", method],
            env={**with_role(GROUPER), "GROWL_ZENOH_MODE": "client"},
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    latencies: dict[int, float] = {}
    grouper_latency: dict[int, float] = {}
    lock = threading.Lock()

    def on_groups(sample: Any) -> None:
        now = time.time_ns()
        g = groups.decode(sample.payload.to_bytes())
        with lock:
            latencies.setdefault(g.seq, (now - g.stamp_ns) / 1e6)
            grouper_latency.setdefault(g.seq, g.latency_ms)

    try:
        from common.health import wait_alive

        robot = open_session(ZenohSettings(mode="client", connect=(endpoint,), security=security(ROBOT)), timeout_s=20)
        viewer = open_session(ZenohSettings(mode="client", connect=(endpoint,), security=security(VIEWER)), timeout_s=20)
        try:
            if "grouper" not in wait_alive(viewer, keys, {"grouper"}, 120):
                raise RuntimeError(f"{mode} grouper did not come up:\n{grouper_log.read_text()[-3000:]}")
            sub = viewer.declare_subscriber(keys.groups, on_groups)
            pub = robot.declare_publisher(keys.people)
            if not wait_for_subscriber(pub, 10, threading.Event()):
                raise RuntimeError(f"{mode}: the grouper never subscribed to {keys.people}")
            rng = random.Random(7)
            warmup = 10
            start = time.monotonic()
            for seq in range(1, frames + warmup + 1):
                pub.put(scene(keys.robot, seq, rng))
                next_at = start + seq / rate
                time.sleep(max(0.0, next_at - time.monotonic()))
            time.sleep(1.0)
            sub.undeclare()
            pub.undeclare()
        finally:
            robot.close()
            viewer.close()
        grouper.send_signal(signal.SIGTERM)
        grouper.wait(15)
        t0 = time.monotonic()
        router.send_signal(signal.SIGTERM)
        router_code = router.wait(15)
        router_stop_s = time.monotonic() - t0
    finally:
        for proc in (grouper, router):
            if proc.poll() is None:
                proc.kill()
                proc.wait(5)
    with lock:
        measured = [v for seq, v in latencies.items() if seq > warmup]
        grouper_ms = [v for seq, v in grouper_latency.items() if seq > warmup]
    if not measured:
        raise RuntimeError(f"{mode}: no groups came back; grouper log:\n{grouper_log.read_text()[-3000:]}")
    return {
        "mode": mode,
        "endpoint_protocol": proto,
        "sent": frames,
        "received": len(measured),
        "p50_ms": statistics.median(measured),
        "p95_ms": percentile(measured, 0.95),
        "grouper_p50_ms": statistics.median(grouper_ms),
        "router_stop_s": router_stop_s,
        "router_exit_code": router_code,
    }


def secure_split_data(frames: int = 150, rounds: int = 2, rate: float = 10.0, method: str = "growl") -> dict[str, Any]:
    """Alternating plain / secure rounds; per-mode figures pool the rounds' frames."""
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="bench-secure-") as tmp:
        folders = create_deployment(Path(tmp) / "deployment", (HOST,))
        log_dir = Path(tmp) / "logs"
        log_dir.mkdir()
        results = []
        for r in range(rounds):
            for mode in MODES if r % 2 == 0 else MODES[::-1]:
                res = run_round(mode, folders, frames, rate, method, log_dir)
                res["round"] = r
                print(json.dumps(res), flush=True)
                results.append(res)
    by_mode = {}
    for mode in MODES:
        rows = [x for x in results if x["mode"] == mode]
        by_mode[mode] = {
            "p50_ms": statistics.median(x["p50_ms"] for x in rows),
            "p95_ms": statistics.median(x["p95_ms"] for x in rows),
            "grouper_p50_ms": statistics.median(x["grouper_p50_ms"] for x in rows),
            "sent": sum(x["sent"] for x in rows),
            "received": sum(x["received"] for x in rows),
            "router_stop_s_max": max(x["router_stop_s"] for x in rows),
        }
    return {
        "command": COMMAND,
        "frames_per_round": frames,
        "rounds": rounds,
        "rate_hz": rate,
        "method": method,
        "rounds_detail": results,
        "modes": by_mode,
        "p50_difference_ms": by_mode["secure"]["p50_ms"] - by_mode["plain"]["p50_ms"],
        "machine": machine(),
        "seconds": time.monotonic() - started,
    }


def secure_split_section(data: dict[str, Any]) -> str:
    """The RESULTS.md section, rendered from ``secure_split_data()``'s dict only."""
    m = data["modes"]
    lines = [
        "## Secure split: groups latency over TLS + mTLS + passwords + access control",
        "",
        f"A real grouper process (`--method {data['method']}`, client mode, the laptop) behind a router on 127.0.0.2; a robot",
        f"session publishes seven people at {data['rate_hz']:g} Hz and a viewer session receives the groups, both in the",
        "benchmark process (one clock): latency = groups at the viewer minus the people payload's `stamp_ns`, two router hops",
        "and the grouping included. `plain`: TCP, no security. `secure`: TLS with certificates of the deployment's CA on",
        "both sides, user/password and the role policy (`python -m common.security init`, `--security`). "
        f"{data['rounds']} round(s) per mode,",
        f"alternating, {data['frames_per_round']} frames each after 10 warm-up frames; figures are the median over rounds.",
        "",
        "| link | p50 (ms) | p95 (ms) | grouper's latency_ms p50 | groups received / sent | router SIGTERM to exit, max (s) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for mode in MODES:
        r = m[mode]
        lines.append(
            f"| {mode} | {r['p50_ms']:.2f} | {r['p95_ms']:.2f} | {r['grouper_p50_ms']:.2f} | {r['received']} / {r['sent']} "
            f"| {r['router_stop_s_max']:.3f} |"
        )
    diff = data["p50_difference_ms"]
    lines += [
        "",
        f"Secure minus plain, p50: {diff:+.2f} ms (target: within 10 ms). What an intruder gets on the same router",
        "(no frames, no injected people or groups, no fake service) is checked by tests/test_security.py.",
        "",
        f"Machine: {data['machine']['cpus']} CPUs ({data['machine']['processor']}), Python {data['machine']['python']}; "
        f"{data['seconds']:.0f} s.",
        "",
        f"    {data['command']}",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_secure_split", description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--rate", type=float, default=10.0)
    parser.add_argument("--method", default="growl")
    args = parser.parse_args(argv)
    data = secure_split_data(args.frames, args.rounds, args.rate, args.method)
    print(secure_split_section(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
