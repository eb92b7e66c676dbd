"""The ROS 2 output adapter's cost per groups payload: conversion to ROS messages and CDR serialisation.

Payloads of 6, 18 and 50 people (random F-formation layouts, ``benchmarks/random_layouts.py``; their
true groups as the payload's confirmed groups, every person with a ``track`` map), encoded as
``growl.groups``. Three timings per payload, each the median over every repeat of every payload:
``convert`` (``ros_samples``: the rosbags message objects), ``convert + CDR`` (``RosBridgeStep.outputs``:
also serialised, what the adapter publishes) and ``step`` (the bytes-in step: also the msgpack decode).
One process, one thread, no Zenoh; the CDR bytes per payload (all samples together) are reported too.

    python -m benchmarks.bench_ros_bridge [--repeats 50] [--save]

``ros_bridge_data()`` measures and returns the figures (the section's builder); ``--save`` writes them
as section ``ros-bridge``'s document, ``benchmarks/results/ros-bridge.json`` (benchmarks/make_results.py);
``ros_bridge_section(data)`` renders the RESULTS.md section from that data only.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.random_layouts import random_scene
from benchmarks.results_common import machine
from common.messages import groups
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import PersonEntry, TrackInfo
from common.ros.group_messages import ros_samples
from services.ros_bridge.step import RosBridgeStep

SECTION = "ros-bridge"
COMMAND = "python -m benchmarks.bench_ros_bridge"
SIZES = (6, 18, 50)
SCENES_PER_SIZE = 10
REPEATS = 50
SEED = 16
STAMP = 1_766_000_000_000_000_000


def payload(n: int, seq: int, rng: np.random.Generator) -> Groups:
    """A groups payload of ``n`` tracked people; the layout's true groups are its confirmed groups."""
    frame = random_scene(rng, n, name=str(seq))
    people = tuple(
        PersonEntry(p.id, p.x, p.y, p.theta, track=TrackInfo(float(rng.uniform(0, 30)), 10, 0.1, -0.1)) for p in frame.people
    )
    where = {p.id: (p.x, p.y) for p in frame.people}
    entries = tuple(
        GroupEntry(
            f"g{k}",
            tuple(members),
            0.8,
            (float(np.mean([where[m][0] for m in members])), float(np.mean([where[m][1] for m in members]))),
            STAMP,
            2.5,
        )
        for k, members in enumerate(frame.groups)
    )
    return Groups("robot", seq, STAMP + seq * 100_000_000, people, entries, GroupModel("growl", "bench", ""), 10.0)


def timed_stages(step: RosBridgeStep, msgs: list[Groups], wire: list[bytes]) -> dict[str, Callable[[int], Any]]:
    """The three stages, each a function of the payload's index."""
    return {
        "convert": lambda i: ros_samples(msgs[i], step.frame_names),
        "convert_cdr": lambda i: step.outputs(msgs[i]),
        "step": lambda i: step(wire[i], "groups/robot"),
    }


def ros_bridge_data(
    repeats: int = REPEATS,
    sizes: tuple[int, ...] = SIZES,
    scenes_per_size: int = SCENES_PER_SIZE,
) -> dict[str, Any]:
    """Time the three stages on every payload; the figures as a JSON-able dict."""
    if repeats < 1 or scenes_per_size < 1 or not sizes or min(sizes) < 1:
        raise ValueError(
            f"need repeats >= 1, scenes_per_size >= 1 and sizes >= 1 person, got {repeats}, {scenes_per_size}, {sizes}"
        )
    step = RosBridgeStep(frame_names={"robot": "base_link"})
    rng = np.random.default_rng(SEED)
    rows = []
    load_before = os.getloadavg()[0]  # a shared machine's other work shows in the figures: say how busy it was
    t_start = time.perf_counter()
    for n in sizes:
        msgs = [payload(n, seq, rng) for seq in range(scenes_per_size)]
        wire = [groups.encode(m) for m in msgs]
        stages = timed_stages(step, msgs, wire)
        cdr_bytes = [sum(len(o.data) for o in step.outputs(m)) for m in msgs]  # also the warm-up
        times: dict[str, list[float]] = {name: [] for name in stages}
        for _ in range(repeats):
            for i in range(len(msgs)):
                for name, run in stages.items():
                    t0 = time.perf_counter()
                    run(i)
                    times[name].append((time.perf_counter() - t0) * 1000.0)
        rows.append(
            {
                "people": n,
                "groups_per_payload": round(statistics.mean(len(m.groups) for m in msgs), 1),
                **{f"{name}_ms": round(statistics.median(values), 3) for name, values in times.items()},
                "cdr_bytes": int(statistics.median(cdr_bytes)),
                "timings_per_stage": len(times["step"]),
            }
        )
    data = {
        "command": COMMAND if repeats == REPEATS else f"{COMMAND} --repeats {repeats}",
        "repeats": repeats,
        "scenes_per_size": scenes_per_size,
        "seed": SEED,
        "machine": machine(load_average_1min=[round(load_before, 2), round(os.getloadavg()[0], 2)]),
        "seconds": round(time.perf_counter() - t_start, 1),
        "rows": rows,
    }
    return data


def ros_bridge_section(data: dict[str, Any]) -> str:
    """The RESULTS.md section, rendered from ``ros_bridge_data()``'s dict only."""
    lines = [
        "## ROS 2 output adapter: cost per groups payload",
        "",
        "What `python -m services.ros_bridge` spends on one `growl.groups` payload, without Zenoh: `convert` builds",
        "the ROS messages (PoseArray, TrackedPersonArray, TrackedGroupArray, one hri_msgs/Group per group,",
        "MarkerArray), `+ CDR` also serialises them with rosbags, `step` also decodes the msgpack payload",
        f"(the whole step). Random F-formation layouts, {data['scenes_per_size']} per size, seed {data['seed']}; "
        f"median over {data['repeats']} repeats of every payload, one thread.",
        "",
        "| people | groups | convert (ms) | + CDR (ms) | step (ms) | CDR bytes |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    lines += [
        f"| {r['people']} | {r['groups_per_payload']:.1f} | {r['convert_ms']:.2f} | {r['convert_cdr_ms']:.2f} | "
        f"{r['step_ms']:.2f} | {r['cdr_bytes']:,} |"
        for r in data["rows"]
    ]
    m = data["machine"]
    lines += [
        "",
        f"Machine: {m['cpus']} CPUs ({m['processor']}), Python {m['python']}, 1-minute load average "
        f"{m['load_average_1min'][0]:.1f} before and {m['load_average_1min'][1]:.1f} after; {data['seconds']:.0f} s.",
        "",
        f"    {data['command']}",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=REPEATS, help="timed passes over every payload (default %(default)s)")
    ap.add_argument("--save", action="store_true", help="write benchmarks/results/ros-bridge.json")
    args = ap.parse_args(argv)
    data = ros_bridge_data(repeats=args.repeats)
    print(ros_bridge_section(data))
    if args.save:
        from benchmarks.make_results import write_document

        print(f"wrote {write_document(SECTION, data, data['command'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
