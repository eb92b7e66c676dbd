"""Accuracy of the whole perception + grouping chain on the demo camera's scenario, offline.

The offline chain of the services' payload steps (``services.pipeline.chain``: depth detector ->
orientation network + placement -> grouper), on the frames the demo source publishes (``DemoScenario``),
scored with Setti's F1 against the scenario's true groups over the integration test's window (frames 10..109, scenes held 0.5 s at
10 fps). ``--oracle`` swaps in the true orientation and/or position of each matched person, to show
which stage the error comes from. The integration test checks that the services over Zenoh give
exactly what this chain gives.

    python -m benchmarks.bench_demo_accuracy --seeds 7 0 1 2 [--oracle none theta pos] [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
from dataclasses import replace

import numpy as np
import torch

from common.angles import angle_difference
from common.camera import DEFAULT_CAMERA
from common.detection import BoxXYXY
from common.group_metric import score_frames
from common.truth_match import match_boxes, relabel
from services.detector.backends import make_backend
from services.grouper.methods import make_method
from services.orientation.orientation_model import OrientationModel
from services.pipeline.chain import OfflineChain, build_chain
from services.sources.demo_camera import DemoScenario, camera_frame_message

ORACLES = ("none", "theta", "pos")
WINDOW = range(10, 110)


def run_seed(seed: int, oracle: str, chain: OfflineChain) -> dict:
    """One demo seed's scored window through ``chain``; with an oracle, the chain's people payload is
    edited (true orientation or position of each matched person) before its grouper step."""
    truths, found, errors = [], [], []
    frames = DemoScenario(seed=seed, rate_hz=10.0, hold_s=0.5).frames()
    for i, fr in enumerate(itertools.islice(frames, WINDOW.stop)):
        if i not in WINDOW:
            continue
        msg = chain.perceive(camera_frame_message(fr, "demo", i, i, DEFAULT_CAMERA))
        boxes: dict[str, BoxXYXY] = {}
        for p in msg.people:
            if p.box is None:
                raise ValueError(
                    f"demo seed {seed}, frame {i}: person {p.id!r} has no box, but every person the chain places is detected"
                )
            boxes[p.id] = p.box
        matched = match_boxes(boxes, fr.truth.boxes, 0.5)
        truth_people = {str(d["id"]): d for d in fr.truth.people}
        people = []
        for p in msg.people:
            truth_id = matched.get(p.id)
            t = None if truth_id is None else truth_people.get(truth_id)
            if t is not None:
                errors.append(abs(float(angle_difference(p.theta, float(t["theta"])))))
                if oracle == "theta":
                    p = replace(p, theta=float(t["theta"]))
                elif oracle == "pos":
                    p = replace(p, x=float(t["x"]), y=float(t["y"]))
            people.append(p)
        groups = chain.group_people(replace(msg, people=tuple(people))).member_groups()
        truths.append(fr.truth.groups)
        found.append(relabel(groups, boxes, fr.truth.boxes))
    score = score_frames(truths, found)
    deg = np.degrees(np.asarray(errors)) if errors else np.zeros(0)
    return {
        "seed": seed,
        "oracle": oracle,
        "f1": round(score.f1, 3),
        "precision": round(score.precision, 3),
        "recall": round(score.recall, 3),
        "frames": score.frames,
        "orientation_mae_deg": round(float(deg.mean()), 1) if len(deg) else None,
        "orientation_flip_rate": round(float((deg > 90).mean()), 3) if len(deg) else None,
    }


def demo_chain(method: str = "growl") -> OfflineChain:
    """The services' default chain: depth detector, bundled orientation model, ``method`` (bundled GROWL)."""
    return build_chain(make_backend("depth"), OrientationModel.load(), method, make_method(method))


SECTION_SEEDS, SECTION_ORACLES = [7, 0, 1, 2], ["none", "theta"]


def demo_accuracy_data() -> dict:
    """Builder of the ``demo-accuracy`` section: seeds 7, 0, 1, 2, with the network's and with true
    orientations (about two minutes of one core)."""
    torch.set_num_threads(1)
    chain = demo_chain("growl")
    rows = [run_seed(s, o, chain) for o in SECTION_ORACLES for s in SECTION_SEEDS]
    return {"window": [WINDOW.start, WINDOW.stop], "seeds": SECTION_SEEDS, "oracles": SECTION_ORACLES, "rows": rows}


def demo_accuracy_section(data: dict) -> str:
    """The docs/RESULTS.md section, rendered from :func:`demo_accuracy_data`'s dict only."""
    rows, (first, stop) = data["rows"], data["window"]
    f1_seed7 = next(r["f1"] for r in rows if r["oracle"] == "none" and r["seed"] == 7)
    mean_network = float(np.mean([r["f1"] for r in rows if r["oracle"] == "none"]))
    target_word = "met" if f1_seed7 >= 0.8 else "**not met**"
    lines = [
        "## End to end on the demo scenario (offline chain = what the services compute)",
        "",
        "Depth detector -> bundled orientation network + placement -> bundled GROWL model, on the frames the",
        f"demo camera publishes (`DemoScenario`, scenes held 0.5 s at 10 fps), frames {first}..{stop - 1}",
        "(the integration test's window; seed 7 is the integration test's). 'true orientation' swaps in",
        "each matched person's true facing direction. Setti F1 at T=2/3. Target of the distributed-system",
        f"issue: >= 0.8 on the integration test's seed 7 — {target_word} ({f1_seed7:.3f}); the mean over the four seeds",
        f"is {mean_network:.3f} (orientation front/back flips and, on some seeds, detection/placement).",
        "",
        "| orientation | seed | F1 @2/3 | P | R | orientation MAE (deg) | flips > 90 deg |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        label = "network" if r["oracle"] == "none" else "true"
        lines.append(
            f"| {label} | {r['seed']} | {r['f1']:.3f} | {r['precision']:.3f} | {r['recall']:.3f} | "
            f"{r['orientation_mae_deg']} | {r['orientation_flip_rate']} |"
        )
    for o, label in (("none", "network"), ("theta", "true")):
        f1s = [r["f1"] for r in rows if r["oracle"] == o]
        lines.append(f"\nMean F1 with {label} orientation: {np.mean(f1s):.3f}.")
    seeds, oracles = " ".join(str(s) for s in data["seeds"]), " ".join(data["oracles"])
    lines += ["", f"    python -m benchmarks.bench_demo_accuracy --seeds {seeds} --oracle {oracles}", ""]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 0, 1, 2])
    ap.add_argument("--oracle", nargs="+", choices=ORACLES, default=["none"])
    ap.add_argument("--method", default="growl")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(1)
    chain = demo_chain(args.method)
    rows = [run_seed(s, o, chain) for o in args.oracle for s in args.seeds]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"demo scenario, frames {WINDOW.start}..{WINDOW.stop - 1}, depth detector, method {args.method}")
    print("| oracle | seed | F1 @2/3 | P | R | orientation MAE (deg) | flips > 90 deg |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['oracle']} | {r['seed']} | {r['f1']:.3f} | {r['precision']:.3f} | {r['recall']:.3f} | "
            f"{r['orientation_mae_deg']} | {r['orientation_flip_rate']} |"
        )
    for o in args.oracle:
        f1s = [r["f1"] for r in rows if r["oracle"] == o]
        print(f"oracle {o}: mean F1 {np.mean(f1s):.3f} over seeds {args.seeds}")


if __name__ == "__main__":
    main()
