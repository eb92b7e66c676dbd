"""Does per-track facing smoothing (or heading fusion for walkers) lower the facing error?

The demo camera's stream (``DemoScenario``, default 4 s scenes at 10 fps, walkers walking, everyone
swaying) goes once through the offline chain's perception (depth detector, bundled orientation
network, placement); each frame's placed people are then tracked by ``RobotTracks`` under each
candidate setting, and the facing each published person carries is compared with the true facing
of the person its detection box matches (IoU >= 0.5). The setting is chosen on validation data
only (``facing_smoothing_data`` says the rule); the test seeds report it beside no smoothing.

    python -m benchmarks.bench_facing_smoothing [--val-seeds 100 101 102] [--test-seeds 7 0 1] [--frames 160] [--json]
    python -m benchmarks.make_results --section facing-smoothing     # the docs/RESULTS.md section

The section also gives the price of publishing confirmed tracks only: Setti F1 of the bundled GROWL
model over the integration test's window (seed 7, 0.5 s scenes, frames 10..109 of a stream that starts
at frame 0), per-frame people against tracks confirmed after 1, 2 or 3 measurements.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from dataclasses import dataclass, replace

import numpy as np

from common.angles import angle_difference
from common.camera import DEFAULT_CAMERA
from common.truth_match import match_boxes
from services.orientation.tracking import MeasuredPerson, TrackerParams
from services.orientation.tracking.robot_tracks import RobotTracks

FRAME_NS = 100_000_000  # 10 fps
# (label, time constant s, fuse heading): candidates, each run on the same perceived frames
CANDIDATES = [
    (f"{'no smoothing' if tau == 0 else f'tau {tau:g} s'}{' + heading' if fuse else ''}", tau, fuse)
    for fuse in (False, True)
    for tau in (0.0, 0.1, 0.2, 0.4, 0.8)
]


@dataclass(frozen=True)
class PerceivedDemoFrame:
    """One demo frame after perception: placed people (x, y, theta) with their boxes, and the truth."""

    stamp_ns: int
    placed: tuple[tuple[float, float, float], ...]
    boxes: tuple[tuple[float, float, float, float], ...]
    truth_boxes: dict[str, tuple[float, float, float, float]]
    truth_theta: dict[str, float]
    truth_walking: dict[str, bool]


def perceive_demo(seed: int, frames: int) -> list[PerceivedDemoFrame]:
    """``frames`` demo frames of ``seed`` through the depth detector, the bundled network and placement."""
    from services.detector.backends import make_backend
    from services.orientation.orientation_model import OrientationModel
    from services.pipeline.chain import build_chain
    from services.sources.demo_camera import DemoScenario, camera_frame_message

    chain = build_chain(make_backend("depth"), OrientationModel.load())  # per-frame people (no tracking)
    scenario = DemoScenario(seed=seed, rate_hz=10.0)
    out = []
    previous: dict[str, tuple[float, float]] = {}
    for i, fr in enumerate(itertools.islice(scenario.frames(), frames)):
        stamp = 10**18 + i * FRAME_NS
        msg = chain.perceive(camera_frame_message(fr, "bench", i, stamp, DEFAULT_CAMERA))
        truth = {str(p["id"]): p for p in fr.truth.people}
        walking = {
            k: k in previous and np.hypot(float(p["x"]) - previous[k][0], float(p["y"]) - previous[k][1]) > 0.03
            for k, p in truth.items()
        }
        previous = {k: (float(p["x"]), float(p["y"])) for k, p in truth.items()}
        out.append(
            PerceivedDemoFrame(
                stamp,
                tuple((p.x, p.y, p.theta) for p in msg.people),
                tuple(p.detection.box for p in msg.people if p.detection is not None),
                dict(fr.truth.boxes),
                {k: float(p["theta"]) for k, p in truth.items()},
                walking,
            )
        )
    return out


def facing_errors(frames: list[PerceivedDemoFrame], params: TrackerParams) -> dict[str, list[float]]:
    """Absolute facing errors (deg) of the published people, all and walkers only, under ``params``."""
    tracks = RobotTracks(params)
    errors: dict[str, list[float]] = {"all": [], "walkers": []}
    for f in frames:
        result = tracks.update(f.stamp_ns, [MeasuredPerson(x, y, t) for x, y, t in f.placed])
        matched = match_boxes({str(i): b for i, b in enumerate(f.boxes)}, f.truth_boxes, 0.5)
        for p in result.published:
            actor = matched.get(str(p.input_index))
            if actor is None:
                continue
            e = float(np.degrees(abs(angle_difference(p.theta, f.truth_theta[actor]))))
            errors["all"].append(e)
            if f.truth_walking.get(actor):
                errors["walkers"].append(e)
    return errors


def summary(errors: list[float]) -> dict[str, float | int | None]:
    if not errors:
        return {"n": 0, "mae_deg": None, "median_deg": None, "flips": None}
    a = np.asarray(errors)
    return {
        "n": len(a),
        "mae_deg": round(float(a.mean()), 2),
        "median_deg": round(float(np.median(a)), 2),
        "flips": round(float((a > 90).mean()), 3),
    }


def evaluate(val_seeds: list[int], test_seeds: list[int], frames: int) -> dict:
    """Every candidate on every seed; the smoothing chosen on the validation seeds only (lowest mean error)."""
    base = TrackerParams()
    perceived = {s: perceive_demo(s, frames) for s in [*val_seeds, *test_seeds]}
    rows = []
    for label, tau, fuse in CANDIDATES:
        params = replace(base, orientation_time_constant_s=tau, fuse_heading=fuse)
        row: dict = {"setting": label, "tau_s": tau, "fuse_heading": fuse}
        for split, seeds in (("val", val_seeds), ("test", test_seeds)):
            errs: dict[str, list[float]] = {"all": [], "walkers": []}
            for s in seeds:
                e = facing_errors(perceived[s], params)
                errs["all"] += e["all"]
                errs["walkers"] += e["walkers"]
            row[split] = {k: summary(v) for k, v in errs.items()}
        rows.append(row)
    best = min((r for r in rows if not r["fuse_heading"]), key=lambda r: r["val"]["all"]["mae_deg"])
    return {
        "val_seeds": val_seeds,
        "test_seeds": test_seeds,
        "frames_per_seed": frames,
        "rows": rows,
        "smoothing": best["setting"],
    }


def confirmation_cost(seed: int, tau_s: float, hold_s: float = 0.5, window: range = range(10, 110)) -> list[dict]:
    """Setti F1@2/3 of bundled GROWL over ``window`` of a demo stream of ``hold_s`` scenes: per-frame
    people, tracks confirmed after 1, 2 or 3 measurements (facing smoothed with ``tau_s``), and 3
    with heading fusion."""
    from common.group_metric import score_frames
    from common.truth_match import relabel
    from services.detector.backends import make_backend
    from services.grouper.methods import make_method
    from services.orientation.orientation_model import OrientationModel
    from services.pipeline.chain import build_chain
    from services.sources.demo_camera import DemoScenario, camera_frame_message

    estimator, growl = OrientationModel.load(), make_method("growl")
    frames = list(itertools.islice(DemoScenario(seed=seed, rate_hz=10.0, hold_s=hold_s).frames(), window.stop))
    msgs = [camera_frame_message(fr, "bench", i, 10**18 + i * FRAME_NS, DEFAULT_CAMERA) for i, fr in enumerate(frames)]
    settings: list[tuple[str, TrackerParams | None]] = [("per-frame people (no tracking)", None)]
    # Scenes teleport everyone: a track published through a miss would be a ghost of the last scene, and
    # without a box the box-matched score counts it as a stranger; off, as in the integration test.
    scene_world = TrackerParams(publish_coasting_s=0.0, orientation_time_constant_s=tau_s)
    for hits in (1, 2, 3):
        settings.append((f"min_hits {hits}", replace(scene_world, min_hits=hits, fuse_heading=False)))
    settings.append(("min_hits 3 + heading fusion", replace(scene_world, min_hits=3, fuse_heading=True)))
    rows = []
    for label, tracking in settings:
        chain = build_chain(make_backend("depth"), estimator, tracking=tracking)
        truths, found = [], []
        for i, m in enumerate(msgs):
            ppl = chain.perceive(m)
            if i not in window or m.truth is None:
                continue
            groups = growl.predict(ppl.to_frame()) if ppl.people else ()
            truths.append(m.truth.groups)
            found.append(relabel(groups, {p.id: p.box for p in ppl.people}, m.truth.boxes))
        s = score_frames(truths, found)
        rows.append({"setting": label, "f1": round(s.f1, 3), "precision": round(s.precision, 3), "recall": round(s.recall, 3)})
    return rows


VALIDATION_STREAM_SEED = 100  # the stream of short scenes the heading-fusion check runs on (a validation seed)
REPORTED_STREAM_SEED = 7  # the integration test's seed, reported beside it


def facing_smoothing_data() -> dict:
    """Builder of the ``facing-smoothing`` section (default seeds and frames; one torch thread).

    Choice, on validation data only: the smoothing time constant with the lowest mean facing error
    on the validation seeds; heading fusion on top only if it lowers that error too and does not
    lower Setti F1 on the validation stream of short scenes (a grouping check: a young track's
    velocity is mostly noise, and every track is young when people appear every 0.5 s).
    """
    import torch

    torch.set_num_threads(1)
    started = time.monotonic()
    result = evaluate([100, 101, 102], [7, 0, 1], 160)
    best = next(r for r in result["rows"] if r["setting"] == result["smoothing"])
    fused = next(r for r in result["rows"] if r["tau_s"] == best["tau_s"] and r["fuse_heading"])
    val_stream = confirmation_cost(VALIDATION_STREAM_SEED, best["tau_s"])
    f1 = {r["setting"]: r["f1"] for r in val_stream}
    fusion = (
        fused["val"]["all"]["mae_deg"] < best["val"]["all"]["mae_deg"] and f1["min_hits 3 + heading fusion"] >= f1["min_hits 3"]
    )
    result["confirmation"] = {"validation": val_stream, "reported": confirmation_cost(REPORTED_STREAM_SEED, best["tau_s"])}
    result["stream_seeds"] = {"validation": VALIDATION_STREAM_SEED, "reported": REPORTED_STREAM_SEED}
    result["chosen"] = fused["setting"] if fusion else best["setting"]
    defaults = TrackerParams()
    chosen = fused if fusion else best
    result["defaults_match"] = (defaults.orientation_time_constant_s, defaults.fuse_heading) == (
        chosen["tau_s"],
        chosen["fuse_heading"],
    )
    result["seconds"] = round(time.monotonic() - started)
    return result


def facing_smoothing_section(data: dict) -> str:
    """The ``facing-smoothing`` section of docs/RESULTS.md, from :func:`facing_smoothing_data`'s dict."""
    rows = data["rows"]
    none = next(r for r in rows if r["tau_s"] == 0 and not r["fuse_heading"])
    chosen = next(r for r in rows if r["setting"] == data["chosen"])
    defaults = "the tracker's defaults" if data["defaults_match"] else "**not** the tracker's defaults"
    lines = [
        "## Person tracks: facing smoothing, heading fusion and the confirmation delay",
        "",
        "The demo camera's stream (4 s scenes at 10 fps, walkers walking, everyone swaying) through the depth detector,",
        "the bundled orientation network and placement; each frame's people tracked (`RobotTracks`, the orientation",
        "service's tracker) under each setting; the facing of each published person against the true facing of the",
        f"person its box matches (IoU >= 0.5). {data['frames_per_seed']} frames per seed, validation seeds",
        f"{data['val_seeds']}, test seeds {data['test_seeds']}. Walkers: people whose true position moved more than",
        "3 cm since the previous frame. Heading fusion blends the measured facing half-way with the track's",
        "direction of motion between 0.5 and 2 m/s.",
        "",
        "| setting | val MAE (deg) | val walkers MAE | test MAE (deg) | test median | test > 90 deg | test walkers MAE | "
        "test walkers > 90 deg |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        v, t = r["val"], r["test"]
        mark = " (chosen)" if r is chosen else ""
        lines.append(
            f"| {r['setting']}{mark} | {v['all']['mae_deg']} | {v['walkers']['mae_deg']} | {t['all']['mae_deg']} | "
            f"{t['all']['median_deg']} | {t['all']['flips']} | {t['walkers']['mae_deg']} | {t['walkers']['flips']} |"
        )
    ct, nt = chosen["test"], none["test"]
    seeds = data["stream_seeds"]
    lines += [
        "",
        "Rule, validation data only: the time constant with the lowest validation mean error; heading fusion on top",
        "only if it lowers that error too and does not lower Setti F1@2/3 on a validation stream of short scenes",
        f"(seed {seeds['validation']}, below). Chosen: {chosen['setting']} ({defaults}). On the test seeds against no",
        f"smoothing: mean facing error {ct['all']['mae_deg']} against {nt['all']['mae_deg']} deg, front/back flips",
        f"{ct['all']['flips']} against {nt['all']['flips']}, walkers {ct['walkers']['mae_deg']} against",
        f"{nt['walkers']['mae_deg']} deg, median {ct['all']['median_deg']} against {nt['all']['median_deg']} deg.",
        "",
        "Price of publishing confirmed tracks only (a one-frame false detection never reaches the grouper; a person",
        "appears min_hits - 1 frames after coming into view), and the grouping check of heading fusion: Setti",
        "F1@2/3 of the bundled GROWL model over frames 10..109 of demo streams of 0.5 s scenes (everyone is replaced",
        f"every 5 frames: the worst case for a tracker), validation seed {seeds['validation']} and the integration",
        f"test's seed {seeds['reported']}, facing smoothed as chosen.",
        "",
        f"| people | F1 @2/3 seed {seeds['validation']} | P | R | F1 @2/3 seed {seeds['reported']} | P | R |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for v, r in zip(data["confirmation"]["validation"], data["confirmation"]["reported"]):
        lines.append(
            f"| {v['setting']} | {v['f1']} | {v['precision']} | {v['recall']} | {r['f1']} | {r['precision']} | {r['recall']} |"
        )
    lines += [
        "",
        "The offline chain's single-frame benchmarks (pipeline evaluate, perception, demo accuracy) keep per-frame",
        "people (`build_chain(tracking=None)`), so their figures stay comparable with those before tracking.",
        "",
        "    python -m benchmarks.make_results --section facing-smoothing",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    import torch

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--val-seeds", type=int, nargs="+", default=[100, 101, 102])
    ap.add_argument("--test-seeds", type=int, nargs="+", default=[7, 0, 1])
    ap.add_argument("--frames", type=int, default=160, help="frames per seed (4 scenes of 4 s at 10 fps)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(1)
    result = evaluate(args.val_seeds, args.test_seeds, args.frames)
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print(f"smoothing chosen on validation seeds {args.val_seeds}: {result['smoothing']}")
    print(
        "| setting | val MAE (deg) | val walkers | test MAE (deg) | test median | test flips > 90 | test walkers MAE | n test |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in result["rows"]:
        v, t = r["val"], r["test"]
        print(
            f"| {r['setting']} | {v['all']['mae_deg']} | {v['walkers']['mae_deg']} | {t['all']['mae_deg']} | "
            f"{t['all']['median_deg']} | {t['all']['flips']} | {t['walkers']['mae_deg']} | {t['all']['n']} |"
        )


if __name__ == "__main__":
    main()
