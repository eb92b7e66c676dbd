"""Many robots on one laptop: one grouper for N robots against one grouper per robot, side by side.

    python -m benchmarks.bench_many_robots [--robots 1 5 20] [--duration 20] [--warmup 5] [--json out.json]
    python -m benchmarks.make_results --section many-robots     # the same with the defaults, into RESULTS.md

For each N, two systems run one after the other on a fresh router (real processes on a free loopback
port, a private namespace): **shared**, one grouper process with ``--robot '*'``, and **per robot**, N
grouper processes with ``--robot robot<i>``. Both group with the bundled GROWL model. The replay tool
simulates N robots (``--robots N``): robot i replays ``salsa_ps`` (18 people a frame) from its own
start at 10 fps, the robots' frames spread evenly in time. After ``--warmup`` seconds the benchmark
measures ``--duration`` seconds, listening here to every people and groups payload:

* groups/s received; per robot, latency = arrival of its groups here minus the frame's capture stamp,
  p50 and p95 (the table gives the median robot's p50 and the worst robot's p95, with its name);
* lost: frames sent in the window with no groups (the grouper's latest-only queues drop a frame
  when a newer one of that robot arrives first; ``dropped`` is the groupers' own counter);
* backlog growth: per robot, the median latency of the last third of the window minus that of the
  first third, worst robot. A backlog that builds up shows as a growing latency;
* CPU (user + system seconds over the window per wall second, 1.0 = one core) and resident memory
  (sum of VmRSS at the end, and of peak VmHWM) of the grouper processes, CPU of the router and of
  the replay tool, and how busy the whole machine was (``/proc/stat``), since other jobs share it.

The target (issue 15): 20 robots at 10 fps on one grouper, no robot's p95 over 150 ms, no backlog
growth (here: growth at most ``MAX_GROWTH_MS``) on this 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import msgpack
import numpy as np

from benchmarks.bench_pipeline import proc_cpu_s, proc_peak_mb
from common.health import service_infos, wait_alive
from common.keys import EveryRobotKeys, Keys, robot_of_key
from common.runtime.local_pipeline import LocalPipeline, ServiceFailed
from services.sources.replay import simulated_robot_ids

COMMAND = "python -m benchmarks.bench_many_robots"
ROBOT_COUNTS = (1, 5, 20)
RATE_HZ = 10.0
DATASET = "salsa_ps"
P95_TARGET_MS = 150.0
MAX_GROWTH_MS = 10.0  # median latency of the last third over the first third: more means a backlog grows
MODES = ("shared", "per-robot")


def proc_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def machine_busy_s() -> float:
    """CPU seconds the whole machine spent not idle (all cores, /proc/stat)."""
    fields = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


class Listener:
    """Every people and groups sample of the namespace, stored raw (decoded after the run, so
    listening costs this process little while the services are measured)."""

    def __init__(self) -> None:
        self.samples: list[tuple[str, int, bytes]] = []  # (key, arrival ns, payload); list.append is atomic

    def __call__(self, sample: Any) -> None:
        self.samples.append((str(sample.key_expr), time.time_ns(), sample.payload.to_bytes()))


def run_system(n_robots: int, mode: str, duration_s: float, warmup_s: float, log_dir: Path) -> dict[str, Any]:
    """One system (``shared`` or ``per-robot`` groupers) under ``n_robots`` simulated robots."""
    robots = simulated_robot_ids("robot", n_robots)
    lp = LocalPipeline(log_dir, prefix="mr")
    listener = Listener()
    groupers = ["grouper"] if mode == "shared" else [f"grouper-{r}" for r in robots]
    try:
        lp.start_router()
        session = lp.session
        assert session is not None
        ns = lp.keys.namespace
        if mode == "shared":
            lp.start("grouper", "-m", "services.grouper", "--method", "growl", "--robot", "*")
        else:
            for robot, name in zip(robots, groupers, strict=True):
                lp.start(name, "-m", "services.grouper", "--method", "growl", "--robot", robot)
        deadline = time.monotonic() + 60 + 15 * len(groupers)
        for robot in robots:
            while "grouper" not in wait_alive(session, Keys(ns, robot), {"grouper"}, timeout_s=1.0):
                dead = [g for g in groupers if lp.procs[g].poll() is not None]
                if dead or time.monotonic() > deadline:
                    raise ServiceFailed(f"groupers not alive for {robot} ({dead} exited): {lp.log_text(groupers[0])}")
        every = EveryRobotKeys(ns)
        subs = [session.declare_subscriber(every.groups, listener), session.declare_subscriber(every.people, listener)]
        lp.start(
            "replay",
            "-m",
            "services.sources",
            "replay",
            "--dataset",
            DATASET,
            "--robots",
            str(n_robots),
            "--robot",
            "robot",
            "--rate",
            f"{RATE_HZ:g}",
            "--loop",
        )
        pids = {name: lp.procs[name].pid for name in [*groupers, "router", "replay"]}
        time.sleep(warmup_s)
        cpu0 = {name: proc_cpu_s(pid) for name, pid in pids.items()}
        busy0, wall0 = machine_busy_s(), time.monotonic()
        t0 = time.time_ns()
        info0 = _grouper_counters(session, ns, robots, mode)
        time.sleep(duration_s)
        t1 = time.time_ns()
        wall = time.monotonic() - wall0
        cpu = {name: (proc_cpu_s(pid) - cpu0[name]) / wall for name, pid in pids.items()}
        busy = (machine_busy_s() - busy0) / wall
        rss = sum(proc_rss_mb(pids[g]) for g in groupers)
        peak = sum(proc_peak_mb(pids[g]) for g in groupers)
        lp.stop("replay")
        time.sleep(1.0)  # the last frames of the window reach the listener
        info1 = _grouper_counters(session, ns, robots, mode)
        for sub in subs:
            sub.undeclare()
    finally:
        lp.stop_all()
    result = _summarise(listener.samples, robots, t0, t1)
    result.update(
        robots=n_robots,
        mode=mode,
        groupers=len(groupers),
        duration_s=round(wall, 2),
        dropped=info1["dropped"] - info0["dropped"],
        rejected=info1["rejected"] - info0["rejected"],
        grouper_cpu_cores=round(sum(cpu[g] for g in groupers), 3),
        grouper_rss_mb=round(rss, 1),
        grouper_peak_rss_mb=round(peak, 1),
        router_cpu_cores=round(cpu["router"], 3),
        replay_cpu_cores=round(cpu["replay"], 3),
        machine_busy_cores=round(busy, 3),
    )
    return result


def _grouper_counters(session: Any, ns: str, robots: tuple[str, ...], mode: str) -> dict[str, int]:
    """Sum of the groupers' dropped / rejected counters (one info for the shared one, one per robot)."""
    total = {"dropped": 0, "rejected": 0}
    for robot in robots[:1] if mode == "shared" else robots:
        info = service_infos(session, Keys(ns, robot)).get("grouper")
        if info is None or isinstance(info, dict):
            raise ServiceFailed(f"no info from the grouper of {robot}: {info}")
        for name in total:
            total[name] += info.counters[name]
    return total


def _summarise(samples: list[tuple[str, int, bytes]], robots: tuple[str, ...], t0: int, t1: int) -> dict[str, Any]:
    """Per-robot figures of the frames captured in [t0, t1)."""
    sent: dict[str, set[int]] = {r: set() for r in robots}
    arrivals: dict[str, list[tuple[int, int]]] = {r: [] for r in robots}  # (stamp, arrival)
    sizes: dict[str, list[int]] = {"people": [], "groups": []}
    for key, arrival, data in samples:
        msg = msgpack.unpackb(data, raw=False)
        stamp, robot = int(msg["stamp_ns"]), robot_of_key(key)
        if not t0 <= stamp < t1 or robot not in sent:
            continue
        if key.startswith("groups/"):
            arrivals[robot].append((stamp, arrival))
            sizes["groups"].append(len(data))
        else:
            sent[robot].add(stamp)
            sizes["people"].append(len(data))
    per_robot: dict[str, dict[str, Any]] = {}
    for robot in robots:
        got = sorted((s, a) for s, a in arrivals[robot] if s in sent[robot])
        lat = [(a - s) / 1e6 for s, a in got]
        third = max(1, len(lat) // 3)
        per_robot[robot] = {
            "sent": len(sent[robot]),
            "received": len(got),
            "p50_ms": round(_pct(lat, 50), 1),
            "p95_ms": round(_pct(lat, 95), 1),
            "max_ms": round(max(lat, default=float("nan")), 1),
            "growth_ms": round(statistics.median(lat[-third:]) - statistics.median(lat[:third]), 1) if lat else None,
        }
    window_s = (t1 - t0) / 1e9
    worst = max(robots, key=lambda r: per_robot[r]["p95_ms"])
    growths = [v["growth_ms"] for v in per_robot.values() if v["growth_ms"] is not None]
    return {
        "groups_per_s": round(sum(v["received"] for v in per_robot.values()) / window_s, 1),
        "sent_per_s": round(sum(v["sent"] for v in per_robot.values()) / window_s, 1),
        "lost": sum(v["sent"] - v["received"] for v in per_robot.values()),
        "sent": sum(v["sent"] for v in per_robot.values()),
        "p50_ms_median_robot": round(statistics.median(v["p50_ms"] for v in per_robot.values()), 1),
        "p95_ms_worst_robot": per_robot[worst]["p95_ms"],
        "worst_robot": worst,
        "max_ms": max(v["max_ms"] for v in per_robot.values()),
        "growth_ms_worst_robot": max(growths) if growths else None,
        "mean_bytes": {kind: round(statistics.mean(v)) if v else None for kind, v in sizes.items()},
        "per_robot": per_robot,
    }


def target_verdict(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Whether one grouper met the 20-robot target, from the shared run with the most robots."""
    shared = [r for r in runs if r["mode"] == "shared"]
    if not shared:
        return {"robots": 0, "met": False}
    r = max(shared, key=lambda x: x["robots"])
    p95_ok = r["p95_ms_worst_robot"] <= P95_TARGET_MS
    growth_ok = r["growth_ms_worst_robot"] is not None and r["growth_ms_worst_robot"] <= MAX_GROWTH_MS
    return {
        "robots": r["robots"],
        "p95_ms_worst_robot": r["p95_ms_worst_robot"],
        "worst_robot": r["worst_robot"],
        "growth_ms_worst_robot": r["growth_ms_worst_robot"],
        "met": bool(p95_ok and growth_ok and r["robots"] >= 20),
    }


def many_robots_data(
    robot_counts: tuple[int, ...] = ROBOT_COUNTS, duration_s: float = 20.0, warmup_s: float = 5.0
) -> dict[str, Any]:
    """Builder of the ``many-robots`` section: every robot count, shared then per-robot groupers."""
    started = time.monotonic()
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench-many-robots-") as tmp:
        for n in robot_counts:
            for mode in MODES:
                run = run_system(n, mode, duration_s, warmup_s, Path(tmp) / f"{mode}-{n}")
                print_run(run)
                runs.append(run)
    return {
        "runs": runs,
        "verdict": target_verdict(runs),
        "rate_hz": RATE_HZ,
        "dataset": DATASET,
        "duration_s": duration_s,
        "warmup_s": warmup_s,
        "machine": f"{os.cpu_count()} CPUs ({platform.machine()}), Python {platform.python_version()}",
        "load_average_at_start": round(os.getloadavg()[0], 2),
        "seconds": round(time.monotonic() - started),
    }


def print_run(r: dict[str, Any]) -> None:
    print(
        f"{r['robots']:3d} robots, {r['mode']:9s} ({r['groupers']} grouper{'s' if r['groupers'] > 1 else ''}): "
        f"{r['groups_per_s']} groups/s of {r['sent_per_s']} sent/s, latency p50 {r['p50_ms_median_robot']} ms "
        f"(median robot), p95 {r['p95_ms_worst_robot']} ms (worst, {r['worst_robot']}), max {r['max_ms']} ms, "
        f"growth {r['growth_ms_worst_robot']} ms, lost {r['lost']}/{r['sent']}, dropped {r['dropped']}, "
        f"groupers {r['grouper_cpu_cores']} cores {r['grouper_rss_mb']} MB (peak {r['grouper_peak_rss_mb']}), "
        f"router {r['router_cpu_cores']} cores, machine busy {r['machine_busy_cores']} cores",
        flush=True,
    )


def many_robots_section(data: dict[str, Any]) -> str:
    """The ``many-robots`` section of docs/RESULTS.md, from :func:`many_robots_data`'s dict."""
    v = data["verdict"]
    lines = [
        "## Many robots on one laptop",
        "",
        f"N simulated robots (`python -m services.sources replay --robots N`, `{data['dataset']}` frames of 18 people,",
        f"{data['rate_hz']:g} fps each, spread evenly in time) into **one** grouper process (`--robot '*'`) or into",
        "**N** grouper processes (one per robot), bundled GROWL model, everything a separate process on the",
        f"loopback of this machine. {data['warmup_s']:g} s warm-up, then {data['duration_s']:g} s measured per system.",
        "Latency: groups arrival at a listener minus the frame's capture stamp, per robot; p50 of the median",
        "robot, p95 of the worst robot. Lost: frames sent in the window without groups. Growth: worst robot's",
        "median latency over the last third of the window minus the first third (a growing backlog shows here).",
        "CPU in cores (1.0 = one core busy), RSS summed over the grouper processes. Lost frames are the",
        "groupers' latest-only drops (`dropped`): a robot's next frame came before its grouper took the last one.",
        "",
        "| robots | groupers | groups/s (sent/s) | p50 / p95 worst (ms) | max (ms) | growth (ms) | lost / sent | dropped "
        "| grouper CPU (cores) | grouper RSS (MB) | router CPU | machine busy (cores) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in data["runs"]:
        groupers = "1 for all" if r["mode"] == "shared" else f"{r['groupers']} (one each)"
        lines.append(
            f"| {r['robots']} | {groupers} | {r['groups_per_s']} ({r['sent_per_s']}) | {r['p50_ms_median_robot']} / "
            f"{r['p95_ms_worst_robot']} | {r['max_ms']} | {r['growth_ms_worst_robot']} | {r['lost']} / {r['sent']} | "
            f"{r['dropped']} | {r['grouper_cpu_cores']} | {r['grouper_rss_mb']} | {r['router_cpu_cores']} | "
            f"{r['machine_busy_cores']} |"
        )
    sizes = [r["mean_bytes"] for r in data["runs"] if r.get("mean_bytes", {}).get("groups")]
    if sizes:
        people_b, groups_b = max(x["people"] for x in sizes), max(x["groups"] for x in sizes)
        top = max(r["robots"] for r in data["runs"])
        lines += [
            "",
            f"Payloads: {people_b} bytes per people frame, {groups_b} bytes per groups payload (means); at {top} "
            f"robots x {data['rate_hz']:g} fps that is {top * data['rate_hz'] * people_b / 1e3:.0f} kB/s into the "
            f"router and {top * data['rate_hz'] * groups_b / 1e3:.0f} kB/s out to each groups subscriber.",
        ]
    verdict = "met" if v["met"] else "not met"
    lines += [
        "",
        f"Target (issue 15: {v['robots']} robots at {data['rate_hz']:g} fps on one grouper, no robot's p95 over "
        f"{P95_TARGET_MS:g} ms, no backlog growth): **{verdict}**: worst robot's p95 {v.get('p95_ms_worst_robot')} ms "
        f"({v.get('worst_robot')}), latency growth {v.get('growth_ms_worst_robot')} ms (limit {MAX_GROWTH_MS:g} ms).",
        "",
        f"Machine: {data['machine']}, load average {data['load_average_at_start']} when it started (the machine is",
        "shared with other jobs: 'machine busy' includes them). " + f"{data['seconds']} s in all.",
        "",
        f"    {COMMAND}",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=list(ROBOT_COUNTS), help="robot counts (default 1 5 20)")
    parser.add_argument("--duration", type=float, default=20.0, help="measured seconds per system (default %(default)s)")
    parser.add_argument("--warmup", type=float, default=5.0, help="seconds before measuring (default %(default)s)")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this file")
    args = parser.parse_args(argv)
    data = many_robots_data(tuple(args.robots), args.duration, args.warmup)
    data["command"] = f"{COMMAND} {shlex.join(sys.argv[1:] if argv is None else argv)}".strip()
    print(many_robots_section(data))
    if args.json:
        args.json.write_text(json.dumps(data, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
