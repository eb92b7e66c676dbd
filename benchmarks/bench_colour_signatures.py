"""What the detector's colour signatures cost per frame, and how well they tell people apart.

    python -m benchmarks.bench_colour_signatures [--frames 60] [--seeds 10 11 12]

Cost: on demo frames (640x480, the continuous world, still robot) the detector step with the
``depth`` backend, timed with ``colour_signatures`` off and on side by side on the same frames, and
the two parts the signatures add: decoding the frame's JPEG colour image (the depth backend alone
never decodes it) and ``frame_signatures`` for the frame's boxes. Medians, one thread.

Separation: per world, each actor's signatures over ``--frames`` x 5 frames (the truth's boxes,
through ``frame_signatures`` as the detector does: a box with too few columns of its own gives
none); the distance of each view from its actor's median (one person) and from every other actor's
median (two people), as percentiles, and the smallest distance between two actors' medians.
Validation seeds only (the tracker's ``colour_gate`` is chosen from these).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import itertools
import json
import statistics
import time
from collections import defaultdict

import numpy as np

from common.camera import DEFAULT_CAMERA
from common.colour_signature import frame_signatures, signature_distance
from common.messages import camera_frame
from services.detector.backends import make_backend
from services.detector.step_payload import DetectorStep
from services.sources.demo_camera import DemoWorld, camera_frame_message


def _median_ms(samples: list[float]) -> float:
    return round(1e3 * statistics.median(samples), 3)


def cost(seed: int, frames: int) -> dict[str, float]:
    world = DemoWorld(seed, 10.0, DEFAULT_CAMERA)
    wires = [
        camera_frame.encode(camera_frame_message(f, "demo", i, 1 + i, DEFAULT_CAMERA))
        for i, f in zip(range(frames), world.frames())
    ]
    off = DetectorStep(make_backend("depth"), colour_signatures=False)
    on = DetectorStep(make_backend("depth"))
    times: dict[str, list[float]] = defaultdict(list)
    people = []
    for wire in wires:
        for name, step in (("step_off", off), ("step_on", on)):
            t0 = time.perf_counter()
            out = step(camera_frame.decode(wire, with_rgb=step.needs_rgb), 0)
            times[name].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        frame = camera_frame.decode(wire, with_rgb=True)
        times["decode_with_colour"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        camera_frame.decode(wire, with_rgb=False)
        times["decode_depth_only"].append(time.perf_counter() - t0)
        assert frame.rgb is not None
        t0 = time.perf_counter()
        frame_signatures(frame.rgb, frame.depth_mm, [d.box for d in out.detections])
        times["signatures"].append(time.perf_counter() - t0)
        people.append(len(out.detections))
    return {**{k: _median_ms(v) for k, v in times.items()}, "median_people": statistics.median(people)}


def separation(seed: int, frames: int) -> dict[str, float]:
    world = DemoWorld(seed, 10.0, DEFAULT_CAMERA)
    views: dict[str, list[np.ndarray]] = defaultdict(list)
    for _, f in zip(range(frames), world.frames()):
        ids = list(f.truth.boxes)
        sigs = frame_signatures(f.rgb, f.depth_mm, [f.truth.boxes[a] for a in ids])
        for a, sig in zip(ids, sigs):
            if sig is not None:
                views[a].append(np.array(sig))
    medians = {a: np.nanmedian(np.array(v), axis=0) for a, v in views.items() if len(v) >= 5}
    one = np.concatenate([signature_distance(np.array(views[a]), m) for a, m in medians.items()])
    two = np.concatenate([signature_distance(np.array(views[a]), medians[b]) for a, b in itertools.permutations(medians, 2)])
    one, two = one[np.isfinite(one)], two[np.isfinite(two)]
    mm = np.array(list(medians.values()))
    between = signature_distance(mm[:, None], mm[None])
    np.fill_diagonal(between, np.inf)
    return {
        "actors": len(medians),
        "views": int(len(one)),
        **{f"one_person_p{q}": round(float(np.percentile(one, q)), 3) for q in (50, 95, 99)},
        **{f"two_people_p{q}": round(float(np.percentile(two, q)), 3) for q in (1, 5)},
        "closest_two_actors": round(float(between.min()), 3),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12])
    args = ap.parse_args(argv)
    print(json.dumps({"cost_ms": cost(args.seeds[0], args.frames)}), flush=True)
    for seed in args.seeds:
        print(json.dumps({"seed": seed, **separation(seed, args.frames * 5)}), flush=True)


if __name__ == "__main__":
    main()
