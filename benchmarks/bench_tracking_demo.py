"""Identity over time on the continuous demo world: the pipeline with and without tracking, side by side.

    python -m benchmarks.bench_tracking_demo [--seconds 60] [--rate 10] [--seeds 0 1] [--motions ...] [--json]
    python -m benchmarks.make_results --section tracking      # the RESULTS.md section (the defaults above)

For each seed and robot motion, the demo camera's frames (``services.sources.demo_camera.DemoWorld``,
the default of ``python -m services.sources demo``) go through the offline chain of the services'
steps (``services.pipeline.chain``: depth detector, bundled orientation network, bundled GROWL)
built three ways from the same frames:

- ``per-frame``: no tracking (``--tracking off`` and the per-frame grouper: people ``p0, p1, ...``
  and group ids that are indices in each payload, as before the tracking issue);
- ``tracking``: the services' defaults (the orientation service's person tracker and the grouper
  service's group tracker with the flags' defaults, ``services/*/cli/serve.py``);
- ``tracking+temporal``: the same people, grouped by the grouper's temporal mode (``--temporal``).

Scores (``benchmarks.tracking_metrics``, counting rules in its docstring): person IDF1, ID switches,
MOTA and the kept-id fraction against the world's actors (0.5 m); partition changes per minute
beside the truth's; group-id switches per true group; time from a true group forming to its first
confirmed publication; false group births per minute; Setti F1 (T=2/3 and T=1, frame-mean P and R)
of the published (confirmed) groups with people relabelled to the actors they matched. Positions
are compared in the payload's frame (``odom`` when the robot moves: the truth is moved there with
the frame's odometry). Speed: ``PersonTracker.update`` + ``GroupTracker.update`` per frame on the
crowds of ``benchmarks.bench_tracking`` and GROWL's ``predict`` on ``benchmarks.bench_growl``'s
random layouts, in the same process, one core.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: must be set before numpy is imported

import argparse
import json
import math
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from benchmarks.tracking_metrics import TrackedFrame, group_scores, match_people, person_scores, visible_run_ceiling
from common.camera import DEFAULT_CAMERA
from common.group_metric import score_frames
from common.messages.camera_frame import OdomPose
from common.messages.groups import Groups
from common.messages.people import People
from common.synthetic.robot_motion import parse_robot_motion
from services.sources.demo_camera import DemoFrame, DemoWorld, camera_frame_message

SPEED_SIZES = (6, 18, 50, 200)
# still; turning round and round (the 20 deg/s); looking around +-15 deg at 20 deg/s
MOTIONS = ("none", "turn:20", "sweep:20:15")
VARIANTS = ("per-frame", "tracking", "tracking+temporal")
NS_PER_S = 1_000_000_000
COMMAND = "python -m benchmarks.make_results --section tracking"


def _default_flags(module: Any) -> argparse.Namespace:
    """The parsed defaults of a service's tracking flags (what the service runs with, unconfigured)."""
    parser = argparse.ArgumentParser()
    module.add_tracking_arguments(parser)
    return parser.parse_args([])


def load_models(method: str = "growl") -> dict[str, Any]:
    """The bundled orientation network and grouping method, and the services' default tracking
    settings (loaded once; ``make_chains`` builds fresh steps from them for each world)."""
    import torch

    from services.grouper.cli import serve as grouper_serve
    from services.grouper.methods import make_method
    from services.orientation.cli import serve as orientation_serve
    from services.orientation.orientation_model import OrientationModel

    torch.set_num_threads(1)
    person_tracking = orientation_serve.tracking_from_args(_default_flags(orientation_serve))
    if person_tracking is None:
        raise RuntimeError("the orientation service's default is --tracking off: nothing to compare")
    options = grouper_serve.step_options(_default_flags(grouper_serve))
    temporal_options = {**options, "temporal_time_constant_s": grouper_serve.DEFAULT_TIME_CONSTANT_S}
    return {
        "method": method,
        "orientation": OrientationModel.load(),
        "grouping": make_method(method),
        "person_tracking": person_tracking,
        "options": options,
        "temporal_options": temporal_options,
        "settings": {
            "person_tracking": {k: v for k, v in vars(person_tracking).items() if not k.startswith("_")},
            "group_tracking": {k: v for k, v in vars(options["tracking"]).items() if not k.startswith("_")},
            "temporal_time_constant_s": temporal_options["temporal_time_constant_s"],
        },
    }


def make_chains(models: dict[str, Any]) -> dict[str, Any]:
    """Fresh steps (no tracks yet) of the three variants; the tracked ones share a perception chain."""
    from services.detector.backends import make_backend
    from services.grouper.step_payload import GrouperStep
    from services.pipeline.chain import build_chain

    method, orientation, grouping = models["method"], models["orientation"], models["grouping"]
    return {
        "per-frame": build_chain(make_backend("depth"), orientation, method, grouping),
        "tracked": build_chain(make_backend("depth"), orientation, tracking=models["person_tracking"]),
        "tracking": GrouperStep(method, grouping, **models["options"]),
        "tracking+temporal": GrouperStep(method, grouping, **models["temporal_options"]),
    }


def _truth_in(frame_id: str, demo: DemoFrame) -> dict[str, tuple[float, float]]:
    """The visible actors' floor positions in the payload's frame (robot, or odom via the frame's pose)."""
    people = {str(p["id"]): (float(p["x"]), float(p["y"])) for p in demo.truth.people}
    if frame_id == "robot":
        return people
    pose = demo.odom if demo.odom is not None else OdomPose(0.0, 0.0, 0.0)
    if frame_id != pose.frame_id:
        raise ValueError(f"payload frame {frame_id!r} is neither 'robot' nor the frame's odometry frame {pose.frame_id!r}")
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return {k: (pose.x + c * x - s * y, pose.y + s * x + c * y) for k, (x, y) in people.items()}


def tracked_frame(demo: DemoFrame, t_s: float, people: People, groups: Groups | None) -> TrackedFrame:
    """What ``tracking_metrics`` scores: truth and published output of one frame in one coordinate frame."""
    return TrackedFrame(
        t_s=t_s,
        truth=_truth_in(people.frame_id, demo),
        truth_groups=[tuple(g) for g in demo.truth.groups],
        truth_group_keys=list(demo.formations),
        people={p.id: (p.x, p.y) for p in people.people},
        groups={} if groups is None else {str(g.id): tuple(g.members) for g in groups.groups},
    )


@dataclass
class VariantRun:
    frames: list[TrackedFrame] = field(default_factory=list)
    step_ms: list[float] = field(default_factory=list)


def run_world(seed: int, motion: str, seconds: float, rate: float, models: dict[str, Any]) -> dict[str, VariantRun]:
    """One demo world through the three variants, frame by frame (tracked variants see the stream in order)."""
    chains = make_chains(models)
    world = DemoWorld(seed, rate, DEFAULT_CAMERA, motion=parse_robot_motion(motion))
    runs = {v: VariantRun() for v in VARIANTS}
    n = int(round(seconds * rate))
    base_ns = 1_700_000_000 * NS_PER_S
    for i, demo in zip(range(n), world.frames()):
        t_s = i / rate
        stamp = base_ns + int(round(t_s * NS_PER_S))
        msg = camera_frame_message(demo, "demo", i, stamp, DEFAULT_CAMERA)
        t0 = time.perf_counter()
        people = chains["per-frame"].perceive(msg)
        groups = chains["per-frame"].group_people(people)
        runs["per-frame"].step_ms.append(1e3 * (time.perf_counter() - t0))
        runs["per-frame"].frames.append(tracked_frame(demo, t_s, people, groups))
        t0 = time.perf_counter()
        tracked_people = chains["tracked"].perceive(msg)
        t1 = time.perf_counter()
        for variant in ("tracking", "tracking+temporal"):
            t2 = time.perf_counter()
            out = chains[variant](tracked_people, stamp)
            runs[variant].step_ms.append(1e3 * (t1 - t0 + time.perf_counter() - t2))
            runs[variant].frames.append(tracked_frame(demo, t_s, tracked_people, out))
    return runs


def setti(frames: Sequence[TrackedFrame], threshold: float) -> float:
    """Setti F1 of the published groups, people relabelled to the actors they matched (others keep their ids)."""
    truths, found = [], []
    for f in frames:
        to_actor = match_people(f.truth, f.people)
        truths.append([list(g) for g in f.truth_groups])
        found.append([[to_actor.get(m, f"published:{m}") for m in g] for g in f.groups.values()])
    return score_frames(truths, found, threshold).f1


def score_run(run: VariantRun, max_age_s: float) -> dict[str, Any]:
    p = person_scores(run.frames)
    g = group_scores(run.frames)
    delays = sorted(g.formation_delays_s)
    return {
        "idf1": round(p.idf1, 3),
        "id_switches": p.id_switches,
        "mota": round(p.mota, 3),
        "kept_id_fraction": round(p.kept_id_fraction, 3),
        "kept_id_ceiling": round(visible_run_ceiling(run.frames, max_age_s), 3),
        "actors": p.actors,
        "actor_frames": p.actor_frames,
        "partition_changes_per_min": round(g.partition_changes / g.minutes, 1),
        "truth_partition_changes_per_min": round(g.truth_partition_changes / g.minutes, 1),
        "true_groups": g.true_groups,
        "true_groups_matched": len(g.switches_per_true_group),
        "median_group_id_switches": g.median_switches,
        "max_group_id_switches": max(g.switches_per_true_group, default=0),
        "groups_formed": len(delays) + g.formed_never_published,
        "formed_never_published": g.formed_never_published,
        "median_formation_delay_s": round(statistics.median(delays), 2) if delays else None,
        "formation_delays_s": [round(d, 2) for d in delays],
        "false_group_births_per_min": round(g.false_births_per_min, 1),
        "published_group_ids": g.published_ids,
        "f1_two_thirds": round(setti(run.frames, 2 / 3), 3),
        "f1_one": round(setti(run.frames, 1.0), 3),
        "chain_ms_median": round(statistics.median(run.step_ms), 1),
    }


def speed_data(sizes: Sequence[int] = SPEED_SIZES, frames: int = 300, warmup: int = 20, growl_frames: int = 40) -> dict[str, Any]:
    """Tracker costs (``bench_tracking.run``) and GROWL's ``predict`` (``bench_growl.inference_data``), one process."""
    from benchmarks import bench_growl, bench_tracking

    rows = []
    for n in sizes:
        t = bench_tracking.run(n, frames, warmup, seed=0)
        rows.append(
            {
                "people": n,
                "person_tracker_ms": round(1e3 * statistics.median(t.people_wall), 3),
                "group_tracker_ms": round(1e3 * statistics.median(t.groups_wall), 3),
                "both_ms": round(1e3 * statistics.median(a + b for a, b in zip(t.people_wall, t.groups_wall)), 3),
                "both_cpu_ms": round(1e3 * statistics.median(t.both_cpu), 3),
            }
        )
    growl = bench_growl.inference_data(sizes=tuple(sizes), frames=growl_frames)
    by_n = {r["people"]: r for r in growl["rows"]}
    for r in rows:
        r["growl_ms"] = round(by_n[r["people"]]["total_ms"], 3)
    return {"rows": rows, "frames": frames, "warmup": warmup, "growl_frames": growl_frames, "growl_model": growl["model_id"]}


def tracking_data(
    seeds: Sequence[int] = (0, 1), motions: Sequence[str] = MOTIONS, seconds: float = 60.0, rate: float = 10.0
) -> dict[str, Any]:
    """The whole measurement: every seed x motion x variant, then the speed table."""
    models = load_models()
    results = []
    for seed in seeds:
        for motion in motions:
            t0 = time.perf_counter()
            runs = run_world(seed, motion, seconds, rate, models)
            for variant, run in runs.items():
                results.append(
                    {"seed": seed, "motion": motion, "variant": variant, **score_run(run, models["person_tracking"].max_age_s)}
                )
            print(f"seed {seed} motion {motion}: {time.perf_counter() - t0:.0f} s", flush=True)
    return {
        "seconds": seconds,
        "rate": rate,
        "settings": models["settings"],
        "results": results,
        "speed": speed_data(),
    }


def _verdict(ok: bool) -> str:
    return "met" if ok else "**not met**"


def tracking_section(data: dict[str, Any]) -> str:
    """docs/RESULTS.md: the tables and the issue's targets, from ``tracking_data``'s dict only."""
    res = data["results"]
    lines = [
        "## Tracking: identity over time on the continuous demo world",
        "",
        f"The demo camera's continuous world ({data['seconds']:.0f} s at {data['rate']:.0f} fps per run), through the",
        "offline chain of the services' steps (depth detector, bundled orientation network, bundled GROWL), three",
        "ways on the same frames: `per-frame` (no tracking: people `p0, p1, ...`, group ids = payload indices),",
        "`tracking` (the services' default person and group trackers) and `tracking+temporal` (the grouper's",
        "`--temporal` mode on the same tracks). People are matched to the world's actors within 0.5 m; counting",
        "rules in `benchmarks/tracking_metrics.py` (IDF1, ID switches and MOTA from `motmetrics`). Groups are the",
        "confirmed ones of each payload. Settings: person tracker "
        + ", ".join(f"{k}={v}" for k, v in data["settings"]["person_tracking"].items())
        + "; group tracker "
        + ", ".join(f"{k}={v}" for k, v in data["settings"]["group_tracking"].items())
        + f"; temporal time constant {data['settings']['temporal_time_constant_s']} s.",
        "",
        "The trackers' defaults were chosen on validation worlds only: seeds 10-14 (from the fifth round of",
        "tuning, 10-19), robot still, `turn:20` and `sweep:20:15`, replayed with `python -m",
        "benchmarks.tracking_replay score --set ...` (the same steps and scores on stored perception); the",
        "seeds in this table were not used to choose them.",
        "`kept id (ceiling)`: the ceiling is that of a tracker that ends a track once it is out of sight for",
        "`max_age_s` (each actor's longest run of visible frames without such a gap); tracks kept while out of",
        "view or hidden (`unseen_max_age_s`) and paired again in `odom` can pass it.",
        "",
        "| seed | robot | variant | IDF1 | ID sw. | MOTA | kept id (ceiling) | partition changes /min (truth) "
        "| group-id sw. median (max) | formation delay median s (never) | false group births /min | F1 @2/3 | F1 @1 |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in res:
        delay = "-" if r["median_formation_delay_s"] is None else f"{r['median_formation_delay_s']:.2f}"
        lines.append(
            f"| {r['seed']} | {r['motion']} | {r['variant']} | {r['idf1']:.3f} | {r['id_switches']} | {r['mota']:.3f} "
            f"| {r['kept_id_fraction']:.2f} ({r['kept_id_ceiling']:.2f}) "
            f"| {r['partition_changes_per_min']:.1f} ({r['truth_partition_changes_per_min']:.1f}) "
            f"| {r['median_group_id_switches']:g} ({r['max_group_id_switches']}) "
            f"| {delay} ({r['formed_never_published']} of {r['groups_formed']}) "
            f"| {r['false_group_births_per_min']:.1f} | {r['f1_two_thirds']:.3f} | {r['f1_one']:.3f} |"
        )
    lines += [
        "",
        "Cost per frame on one core (medians): the person and group trackers on `bench_tracking`'s crowds",
        f"({data['speed']['frames']} frames after {data['speed']['warmup']} warm-up), GROWL's `predict` on",
        f"`bench_growl`'s random layouts ({data['speed']['growl_frames']} frames, model {data['speed']['growl_model']}),",
        "same process.",
        "",
        "| people | PersonTracker (ms) | GroupTracker (ms) | both (ms) | both, thread CPU (ms) | GROWL predict (ms) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for s in data["speed"]["rows"]:
        lines.append(
            f"| {s['people']} | {s['person_tracker_ms']:.3f} | {s['group_tracker_ms']:.3f} | {s['both_ms']:.3f} "
            f"| {s['both_cpu_ms']:.3f} | {s['growl_ms']:.3f} |"
        )
    still = [r for r in res if r["motion"] == "none" and r["variant"] == "tracking"]
    turning = [r for r in res if r["motion"].startswith("turn") and r["variant"] == "tracking"]
    speed = {s["people"]: s["both_ms"] for s in data["speed"]["rows"]}
    cpu = {s["people"]: s["both_cpu_ms"] for s in data["speed"]["rows"]}
    targets = []
    for r in still:
        seed = r["seed"]
        ratio = r["partition_changes_per_min"] / max(r["truth_partition_changes_per_min"], 1e-9)
        targets += [
            f"- seed {seed}, still robot: partition changes <= 1.5x the truth's — {_verdict(ratio <= 1.5)} "
            f"({r['partition_changes_per_min']:.1f} against {r['truth_partition_changes_per_min']:.1f} per minute, {ratio:.2f}x)",
            f"- seed {seed}: each person keeps one published id in >= 85% of its frames — "
            f"{_verdict(r['kept_id_fraction'] >= 0.85)} ({100 * r['kept_id_fraction']:.0f}%)",
            f"- seed {seed}: median group-id switches per true group 0 — {_verdict(r['median_group_id_switches'] == 0)} "
            f"({r['median_group_id_switches']:g} over {r['true_groups_matched']} matched true groups)",
            f"- seed {seed}: person IDF1 >= 0.85 with the depth detector — {_verdict(r['idf1'] >= 0.85)} ({r['idf1']:.3f})",
            f"- seed {seed}: Setti F1@2/3 per frame >= 0.90 — {_verdict(r['f1_two_thirds'] >= 0.90)} ({r['f1_two_thirds']:.3f})",
        ]
    for r in turning:
        targets.append(
            f"- seed {r['seed']}, robot {r['motion']} (deg/s): person IDF1 >= 0.8 — "
            f"{_verdict(r['idf1'] >= 0.8)} ({r['idf1']:.3f})"
        )
    if 18 in speed and 200 in speed:
        targets.append(
            f"- tracking + group tracking <= 2 ms per frame at 18 people and <= 10 ms at 200 — wall time "
            f"{_verdict(speed[18] <= 2 and speed[200] <= 10)} ({speed[18]:.3f} and {speed[200]:.3f} ms), "
            f"thread CPU time {_verdict(cpu[18] <= 2 and cpu[200] <= 10)} ({cpu[18]:.3f} and {cpu[200]:.3f} ms)"
        )
    lines += ["", "Targets of the tracking issue (the `tracking` rows):", "", *targets, "", f"    {COMMAND}", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--motions", nargs="+", default=list(MOTIONS))
    ap.add_argument("--no-speed", action="store_true", help="leave out the tracker/GROWL cost table")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    models = load_models()
    results = []
    for seed in args.seeds:
        for motion in args.motions:
            runs = run_world(seed, motion, args.seconds, args.rate, models)
            results += [
                {"seed": seed, "motion": motion, "variant": v, **score_run(r, models["person_tracking"].max_age_s)}
                for v, r in runs.items()
            ]
    data = {"seconds": args.seconds, "rate": args.rate, "settings": models["settings"], "results": results}
    data["speed"] = (
        {"rows": [], "frames": 0, "warmup": 0, "growl_frames": 0, "growl_model": "-"} if args.no_speed else speed_data()
    )
    print(json.dumps(data, indent=1) if args.json else tracking_section(data))


if __name__ == "__main__":
    main()
