"""The grouper service's step with the bundled GROWL model, before and after one network pass per frame.

Before: the step asked the method for the groups (``predict``) and then for the pair probabilities
(``pair_probabilities``), so GROWL encoded and scored every frame twice. After: ``GrouperStep``
asks once (``predict_with_probabilities``) and GROWL derives both from one pass. ``two_call_step``
below is a copy of the old step's body, kept here as the "before".

Both steps run in one process on one torch thread, on the same ``growl.people`` payloads (random
F-formation layouts of 6, 18 and 50 people, ``benchmarks/random_layouts.py``), interleaved (before,
after, before, ... with the order alternating per repeat, so drifts of the machine hit both), and
each is reported as the median over all repeats. Both must publish the same groups and the same
probabilities on every payload, or the benchmark fails.

    python -m benchmarks.bench_grouper_step [--repeats 200]

``grouper_step_data()`` measures and writes ``benchmarks/results/grouper-step.json``;
``grouper_step_section(data)`` renders the RESULTS.md section from that data only.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.random_layouts import random_scene
from benchmarks.results_common import machine
from common.messages.groups import GroupEntry, Groups
from common.messages.people import People, PersonEntry
from common.messages.trace import Stage
from services.grouper.group_tracking import GroupTrackerParams
from services.grouper.service import load_method
from services.grouper.step_payload import GrouperStep

RESULT_FILE = Path(__file__).resolve().parent / "results" / "grouper-step.json"
COMMAND = "python -m benchmarks.bench_grouper_step"
SIZES = (6, 18, 50)
SCENES_PER_SIZE = 10
REPEATS = 200
SEED = 14


def two_call_step(step: GrouperStep, msg: People, received_ns: int) -> Groups:
    """The grouper step as it was before one pass per frame: ``predict``, then ``pair_probabilities``."""
    frame = msg.to_frame()
    n = len(frame)
    if n >= 2:
        members = step.estimator.predict(frame)
        probs = step.estimator.pair_probabilities(frame)
    else:
        members, probs = (), None
    if probs is not None:
        probs = np.asarray(probs, dtype=np.float32)
        if probs.shape != (n, n):
            raise ValueError(f"method {step.method} returned pair probabilities of shape {probs.shape} for {n} people")
    index = {pid: i for i, pid in enumerate(frame.ids)}
    positions = frame.positions()
    entries = []
    for gid, group in enumerate(members):
        rows = [index[pid] for pid in group]
        confidence = None
        if probs is not None and len(rows) >= 2:
            sub = probs[np.ix_(rows, rows)]
            confidence = float(np.clip(sub[~np.eye(len(rows), dtype=bool)].mean(), 0.0, 1.0))
        cx, cy = positions[rows].mean(axis=0)
        entries.append(GroupEntry(str(gid), tuple(group), confidence, (float(cx), float(cy))))
    now = step.clock()
    stage = Stage("grouper", step.model.model_id, step.model.sha256, step.incarnation, received_ns, now)
    return Groups(
        robot=msg.robot,
        seq=msg.seq,
        stamp_ns=msg.stamp_ns,
        people=msg.people,
        groups=tuple(entries),
        model=step.model,
        latency_ms=(now - msg.stamp_ns) / 1e6,
        frame_id=msg.frame_id,
        pair_ids=tuple(frame.ids) if probs is not None else None,
        pair_probabilities=probs,
        trace=(*msg.trace, stage),
    )


def payloads(n: int, count: int, rng: np.random.Generator) -> list[People]:
    """``count`` people payloads of ``n`` people each, as the orientation service would publish them."""
    out = []
    for k in range(count):
        frame = random_scene(rng, n, name=f"n{n}_{k}")
        people = tuple(PersonEntry(p.id, p.x, p.y, p.theta) for p in frame.people)
        out.append(People("bench", k, 0, people, frame_id="robot", source="bench"))
    return out


def same_groups(a: Groups, b: Groups) -> bool:
    """Same member sets with the same confidences (group ids and member order aside: the tracked step
    names groups by track and sorts members)."""

    def norm(g: Groups) -> dict[frozenset[str], float | None]:
        return {frozenset(e.members): e.confidence for e in g.groups}

    def close(x: float | None, y: float | None) -> bool:
        return (x is None and y is None) or (x is not None and y is not None and abs(x - y) <= 1e-6)

    na, nb = norm(a), norm(b)
    return na.keys() == nb.keys() and all(close(na[k], nb[k]) for k in na)


def _same(a: Groups, b: Groups) -> bool:
    """Same groups, confidences and pair probabilities (bit for bit: one network, same inputs)."""
    if not same_groups(a, b):
        return False
    if a.pair_probabilities is None or b.pair_probabilities is None:
        return a.pair_probabilities is None and b.pair_probabilities is None
    return bool(np.array_equal(a.pair_probabilities, b.pair_probabilities))


def grouper_step_data(
    repeats: int = REPEATS,
    sizes: tuple[int, ...] = SIZES,
    scenes_per_size: int = SCENES_PER_SIZE,
    result_file: Path | None = RESULT_FILE,
) -> dict[str, Any]:
    """Time the two steps side by side; write the result JSON (unless ``result_file`` is None) and return it."""
    if repeats < 1 or scenes_per_size < 1 or not sizes or min(sizes) < 2:
        raise ValueError(
            f"need repeats >= 1, scenes_per_size >= 1 and sizes >= 2 people, got {repeats}, {scenes_per_size}, {sizes}"
        )
    torch.set_num_threads(1)
    estimator = load_method("growl", {}, None)
    step = GrouperStep("growl", estimator, tracking=GroupTrackerParams(confirm_s=0.0))

    def tracked(m: People) -> Groups:
        step.robots.clear()  # each call from a fresh tracking state: the payloads repeat one stamp
        return step(m, 0)

    variants = {"before": lambda m: two_call_step(step, m, 0), "after": tracked}
    rng = np.random.default_rng(SEED)
    rows = []
    t_start = time.perf_counter()
    for n in sizes:
        msgs = payloads(n, scenes_per_size, rng)
        for m in msgs:  # warm-up, and the check that both publish the same thing
            if not _same(variants["before"](m), variants["after"](m)):
                raise AssertionError(f"before and after differ on a payload of {n} people (seq {m.seq})")
        times: dict[str, list[float]] = {"before": [], "after": []}
        for r in range(repeats):
            order = ("before", "after") if r % 2 == 0 else ("after", "before")
            for m in msgs:
                for name in order:
                    t0 = time.perf_counter()
                    variants[name](m)
                    times[name].append((time.perf_counter() - t0) * 1000.0)
        before, after = statistics.median(times["before"]), statistics.median(times["after"])
        rows.append(
            {
                "people": n,
                "before_ms": round(before, 3),
                "after_ms": round(after, 3),
                "speedup": round(before / after, 2),
                "timings_per_variant": len(times["before"]),
                "same_output": True,
            }
        )
    data = {
        "command": COMMAND if repeats == REPEATS else f"{COMMAND} --repeats {repeats}",
        "model_id": str(getattr(estimator, "model_id", "")),
        "sha256": str(getattr(estimator, "sha256", "")),
        "torch_threads": torch.get_num_threads(),
        "repeats": repeats,
        "scenes_per_size": scenes_per_size,
        "seed": SEED,
        "machine": machine(torch=torch.__version__),
        "seconds": round(time.perf_counter() - t_start, 1),
        "rows": rows,
    }
    if result_file is not None:
        import json

        result_file.parent.mkdir(parents=True, exist_ok=True)
        result_file.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return data


def grouper_step_section(data: dict[str, Any]) -> str:
    """The RESULTS.md section, rendered from ``grouper_step_data()``'s dict only."""
    lines = [
        "## Grouper step: GROWL once per frame",
        "",
        "The grouper service's step with the bundled GROWL model (`" + data["model_id"] + "`), before and after it asks",
        "the model once per frame for both the groups and the pair probabilities it publishes (before: `predict`,",
        "then `pair_probabilities`, two network passes). Same `growl.people` payloads for both (random F-formation",
        f"layouts, {data['scenes_per_size']} per size, seed {data['seed']}), interleaved, {data['torch_threads']} torch thread; "
        f"median over {data['repeats']} repeats of every payload.",
        "Both publish the same groups and probabilities on every payload.",
        "",
        "| people | before (ms) | after (ms) | before / after |",
        "| --- | --- | --- | --- |",
    ]
    lines += [f"| {r['people']} | {r['before_ms']:.2f} | {r['after_ms']:.2f} | {r['speedup']:.2f}x |" for r in data["rows"]]
    m = data["machine"]
    lines += [
        "",
        f"Machine: {m['cpus']} CPUs ({m['processor']}), Python {m['python']}, torch {m['torch']}; {data['seconds']:.0f} s.",
        "",
        f"    {data['command']}",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=REPEATS, help="timed passes over every payload, per variant")
    args = ap.parse_args()
    print(grouper_step_section(grouper_step_data(repeats=args.repeats)))


if __name__ == "__main__":
    main()
