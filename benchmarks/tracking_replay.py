"""Fast re-runs of the tracking benchmark's tracked variants, for choosing tracker parameters.

    python -m benchmarks.tracking_replay record [--seeds 10 ... 19] --motions none turn:20 sweep:20:15 [--cache DIR]
    python -m benchmarks.tracking_replay score [--seeds 10 ... 19] --motions none turn:20 sweep:20:15 [--set name=value ...]

Why: one demo world through the whole chain (render, depth detector, orientation network) takes
about 40 s, and the trackers are a small part of it. ``record`` runs the perception of
``benchmarks.bench_tracking_demo`` once per world and stores, per frame, the detections, the
depth frame's metadata (no image), the placed people (``orient_and_place``'s output) and the
frame's truth. ``score`` replays those frames through a fresh ``OrientationStep`` with tracking
(its ``orient_and_place`` answered from the store, everything else the service's own code) and
the grouper's ``GrouperStep``, and scores them with ``bench_tracking_demo.score_run``: the same
figures as the benchmark for the same parameters (tests/test_tracking_replay.py: a replay gives
the frames a full run gives). Parameters are set with ``--set person.NAME=VALUE`` (``TrackerParams``)
or ``--set group.NAME=VALUE`` (``GroupTrackerParams``).

Tuning uses validation worlds only (seeds other than the benchmark's reported 0 and 1): by
default the ten seeds 10-19 (``VALIDATION_SEEDS``). Until the fifth round of tuning it was 10-14;
a change that gained on those five (a height gate in the frame-to-frame pairing) did not on ten.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import json
import pickle
import statistics
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import bench_tracking_demo as demo_bench

_EMPTY_RGB = np.zeros((0, 0, 3), dtype=np.uint8)
_EMPTY_DEPTH = np.zeros((0, 0), dtype=np.uint16)
VALIDATION_SEEDS = tuple(range(10, 20))
DEFAULT_CACHE = Path(os.environ.get("GROWL_TRACKING_CACHE", "/tmp/growl-tracking-cache"))


def _cache_file(cache: Path, seed: int, motion: str, seconds: float, rate: float) -> Path:
    safe = motion.replace(":", "_")
    return cache / f"seed{seed}-{safe}-{seconds:g}s-{rate:g}hz.pkl"


@contextmanager
def _orient_and_place_as(function: Any) -> Iterator[None]:
    """Swap ``services.orientation.step.orient_and_place`` (what ``OrientationStep`` calls) for a while."""
    import services.orientation.step as orientation_step

    original = orientation_step.orient_and_place
    orientation_step.orient_and_place = function
    try:
        yield
    finally:
        orientation_step.orient_and_place = original


def record(seed: int, motion: str, seconds: float, rate: float, models: dict[str, Any], cache: Path) -> Path:
    """Run one world's perception once and store what the trackers need; returns the file."""
    import services.orientation.step as orientation_step
    from common.camera import DEFAULT_CAMERA
    from common.synthetic.robot_motion import parse_robot_motion
    from services.detector.backends import make_backend
    from services.pipeline.chain import build_chain
    from services.sources.demo_camera import DemoWorld, camera_frame_message

    chain = build_chain(make_backend("depth"), models["orientation"], tracking=models["person_tracking"])
    placed_of: dict[int, Any] = {}
    real = orientation_step.orient_and_place

    def recording(depth_mm: Any, found: Any, camera: Any, model: Any, mode: str = "metric") -> Any:
        out = real(depth_mm, found, camera, model, mode=mode)
        placed_of[current[0]] = out
        return out

    frames = []
    current = [0]
    world = DemoWorld(seed, rate, DEFAULT_CAMERA, motion=parse_robot_motion(motion))
    n = int(round(seconds * rate))
    base_ns = 1_700_000_000 * demo_bench.NS_PER_S
    with _orient_and_place_as(recording):
        for i, frame in zip(range(n), world.frames()):
            t_s = i / rate
            stamp = base_ns + int(round(t_s * demo_bench.NS_PER_S))
            msg = camera_frame_message(frame, "demo", i, stamp, DEFAULT_CAMERA)
            current[0] = i
            detections = chain.detect(msg, chain.clock())
            light = replace(msg, depth_mm=msg.depth_mm[:1, :1], rgb=None, truth=None)
            frames.append(
                {
                    "t_s": t_s,
                    "stamp": stamp,
                    "detections": detections,
                    "depth": light,
                    "placed": None,
                    "demo": replace(frame, rgb=_EMPTY_RGB, depth_mm=_EMPTY_DEPTH),  # the truth and pose, no images
                }
            )
            chain.orient(detections, msg, chain.clock())
            frames[-1]["placed"] = placed_of.get(i, [])
    cache.mkdir(parents=True, exist_ok=True)
    path = _cache_file(cache, seed, motion, seconds, rate)
    with open(path, "wb") as f:
        pickle.dump(frames, f)
    return path


def load(seed: int, motion: str, seconds: float, rate: float, cache: Path) -> list[dict[str, Any]]:
    path = _cache_file(cache, seed, motion, seconds, rate)
    if not path.exists():
        raise SystemExit(
            f"{path}: not recorded; run `python -m benchmarks.tracking_replay record --seeds {seed} --motions {motion}`"
        )
    with open(path, "rb") as f:
        frames: list[dict[str, Any]] = pickle.load(f)
    return frames


def replay(
    frames: Sequence[dict[str, Any]],
    person: Any,
    group: Any,
    models: dict[str, Any],
    temporal: bool = False,
    temporal_time_constant_s: float | None = None,
) -> demo_bench.VariantRun:
    """The tracked variant (or tracked+temporal) of ``bench_tracking_demo.run_world`` on stored frames."""
    from services.grouper.step_payload import GrouperStep
    from services.orientation.step_payload import OrientationStep

    placed = {i: f["placed"] for i, f in enumerate(frames)}
    current = [0]

    def stored(depth_mm: Any, found: Any, camera: Any, model: Any, mode: str = "metric") -> Any:
        return placed[current[0]]

    orient = OrientationStep(models["orientation"], tracking=person)
    options = {**models["options"], "tracking": group}
    if temporal:
        default_tau = models["temporal_options"]["temporal_time_constant_s"]
        options["temporal_time_constant_s"] = temporal_time_constant_s or default_tau
    grouper = GrouperStep(models["method"], models["grouping"], **options)
    run = demo_bench.VariantRun()
    with _orient_and_place_as(stored):
        for i, f in enumerate(frames):
            current[0] = i
            t0 = time.perf_counter()
            people = orient(f["detections"], f["depth"], f["stamp"])
            out = grouper(people, f["stamp"])
            run.step_ms.append(1e3 * (time.perf_counter() - t0))  # trackers and grouping, no perception
            run.frames.append(demo_bench.tracked_frame(f["demo"], f["t_s"], people, out))
    return run


def _parse_value(text: str, current: Any) -> Any:
    if isinstance(current, bool):
        return text.lower() in ("1", "true", "on", "yes")
    return type(current)(text)


def params_with(settings: Sequence[str], person: Any, group: Any) -> tuple[Any, Any]:
    """``person.NAME=VALUE`` / ``group.NAME=VALUE`` overrides applied to the two parameter sets."""
    for item in settings:
        key, _, value = item.partition("=")
        which, _, name = key.partition(".")
        target = person if which == "person" else group if which == "group" else None
        if target is None or name not in {f.name for f in fields(target)}:
            raise SystemExit(f"--set {item!r}: expected person.NAME=VALUE or group.NAME=VALUE with a known NAME")
        new = replace(target, **{name: _parse_value(value, getattr(target, name))})
        person, group = (new, group) if which == "person" else (person, new)
    return person, group


KEYS = (
    "idf1",
    "id_switches",
    "kept_id_fraction",
    "partition_changes_per_min",
    "truth_partition_changes_per_min",
    "median_group_id_switches",
    "false_group_births_per_min",
    "f1_two_thirds",
    "f1_one",
)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("action", choices=("record", "score"))
    ap.add_argument("--seeds", type=int, nargs="+", default=list(VALIDATION_SEEDS))
    ap.add_argument("--motions", nargs="+", default=["none", "turn:20"])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    ap.add_argument("--set", dest="settings", nargs="*", default=[])
    ap.add_argument("--temporal", action="store_true", help="the grouper's temporal mode (the tracking+temporal variant)")
    ap.add_argument("--temporal-time-constant-s", type=float, default=None, help="its memory (default: the service's)")
    ap.add_argument("--per-world", action="store_true", help="print each world's figures, not only the means")
    args = ap.parse_args(argv)
    models = demo_bench.load_models()
    if args.action == "record":
        for seed in args.seeds:
            for motion in args.motions:
                print(record(seed, motion, args.seconds, args.rate, models, args.cache), flush=True)
        return
    person, group = params_with(args.settings, models["person_tracking"], models["options"]["tracking"])
    by_motion: dict[str, list[dict[str, Any]]] = {}
    for motion in args.motions:
        for seed in args.seeds:
            frames = load(seed, motion, args.seconds, args.rate, args.cache)
            run = replay(frames, person, group, models, args.temporal, args.temporal_time_constant_s)
            scores = demo_bench.score_run(run, person.max_age_s)
            by_motion.setdefault(motion, []).append(scores)
            if args.per_world:
                print(json.dumps({"seed": seed, "motion": motion, **{k: scores[k] for k in KEYS}}), flush=True)
    for motion, rows in by_motion.items():
        mean = {k: round(statistics.fmean(float(r[k]) for r in rows), 3) for k in KEYS}
        ratio = statistics.fmean(r["partition_changes_per_min"] / max(r["truth_partition_changes_per_min"], 1e-9) for r in rows)
        print(json.dumps({"motion": motion, "settings": args.settings, "partition_ratio": round(ratio, 2), **mean}), flush=True)


if __name__ == "__main__":
    main()
