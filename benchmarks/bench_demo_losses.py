"""Where the demo scenario's F1 is lost, and whether a temporal orientation filter could win it back.

The offline chain (``services.pipeline.chain``, as in ``bench_demo_accuracy``: depth detector ->
orientation network with flip TTA -> placement -> bundled GROWL, the integration test's window and
scenario) runs once per seed; each
frame's placed people and their box match to the truth are kept, then regrouped under
counterfactuals that each remove one source of error:

* ``network``: what the services compute;
* ``unflip``: matched people whose orientation is off by more than 90 deg turned by 180 deg (the
  front/back flips gone, every other orientation error kept);
* ``true-theta``: the true orientation of every matched person;
* ``true-pos``: the true floor position of every matched person (network orientation);
* ``no-fp``: detections matching no true person (IoU < 0.5) dropped;
* ``track-vote``: the upper bound of any temporal orientation filter. Each true person is followed
  through its scene with its *true identity* (perfect association, which a real tracker does not
  have) and every estimate more than 90 deg from the track's circular mean over the *whole* scene
  (past and future frames, weighted by flip-TTA agreement) is turned by 180 deg;
* ``pair-ema`` and ``partition-vote``: the grouper seeing the previous frames, again with true
  identities (association across frames is free): GROWL's link probabilities averaged per pair of
  people over time (exponential, weight ``EMA_ALPHA`` on the newest frame) before grouping; or the
  partition that most of the last ``VOTE_FRAMES`` frames gave (restricted to the people present now,
  counting only frames in which all of them were seen; ties keep the current one);
* with ``--detector truth`` the same on the true boxes (perfect detection).

Flip persistence: each flipped person-frame is classed by how many frames of its track (one true
person within one scene: the demo resamples the layout every ``hold`` = 5 frames) are flipped.

    python -m benchmarks.bench_demo_losses --seeds 7 0 1 2 [--detector depth truth] [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from benchmarks.bench_demo_accuracy import WINDOW
from common.angles import wrap_angle
from common.camera import DEFAULT_CAMERA
from common.detection import BoxXYXY, box_iou
from common.group_metric import score_frames
from common.messages.people import People, PersonEntry
from common.scene import Frame, Person
from common.truth_match import match_boxes, relabel
from services.detector.backends import make_backend
from services.grouper.methods import make_method
from services.orientation.orientation_model import OrientationModel
from services.orientation.preprocess import crop_depth
from services.pipeline.chain import OfflineChain, build_chain
from services.sources.demo_camera import DemoScenario, camera_frame_message

COUNTERFACTUALS = ("network", "unflip", "true-theta", "true-pos", "no-fp", "track-vote")
TEMPORAL_GROUPERS = ("pair-ema", "partition-vote")
EMA_ALPHA = 0.5
VOTE_FRAMES = 5
FLIP = np.pi / 2


@dataclass
class Seen:
    """One placed person of one frame: what the chain estimated and, if its box matched, the truth."""

    x: float
    y: float
    theta: float
    box: tuple[float, float, float, float]
    tta_disagreement: float  # radians between the plain and the mirrored crop's estimate
    truth_id: str | None = None
    true_x: float = 0.0
    true_y: float = 0.0
    true_theta: float = 0.0
    missed_iou: float = 0.0  # unmatched detections: best IoU with a true person no detection matched

    @property
    def flipped(self) -> bool:
        return self.truth_id is not None and abs(float(wrap_angle(self.theta - self.true_theta))) > FLIP


@dataclass
class SeenFrame:
    index: int
    scene: int
    people: list[Seen]
    truth_groups: tuple
    truth_boxes: dict


def perceive_seed(seed: int, chain: OfflineChain) -> list[SeenFrame]:
    """The scored window of one demo seed through the chain's detector and orientation steps."""
    out = []
    frames = DemoScenario(seed=seed, rate_hz=10.0, hold_s=0.5).frames()
    for i, fr in enumerate(itertools.islice(frames, WINDOW.stop)):
        if i not in WINDOW:
            continue
        placed = chain.perceive(camera_frame_message(fr, "demo", i, i, DEFAULT_CAMERA)).people
        boxes: list[BoxXYXY] = []
        for p in placed:
            if p.box is None:
                raise ValueError(
                    f"demo seed {seed}, frame {i}: person {p.id!r} has no box, but every person the chain places is detected"
                )
            boxes.append(p.box)
        disagreement = tta_disagreement(chain.orient.model, fr.depth_mm, boxes)
        matched = match_boxes({p.id: box for p, box in zip(placed, boxes)}, fr.truth.boxes, 0.5)
        truth = {str(d["id"]): d for d in fr.truth.people}
        people = []
        for k, (p, box) in enumerate(zip(placed, boxes)):
            s = Seen(p.x, p.y, p.theta, box, float(disagreement[k]))
            truth_id = matched.get(p.id)
            t = None if truth_id is None else truth.get(truth_id)
            if t is not None:
                s.truth_id, s.true_x, s.true_y, s.true_theta = str(t["id"]), float(t["x"]), float(t["y"]), float(t["theta"])
            else:
                missed = [b for tid, b in fr.truth.boxes.items() if tid not in matched.values()]
                s.missed_iou = max((box_iou(box, b) for b in missed), default=0.0)
            people.append(s)
        out.append(SeenFrame(i, fr.scene, people, fr.truth.groups, dict(fr.truth.boxes)))
    return out


def tta_disagreement(estimator, depth_mm: np.ndarray, boxes: Sequence) -> np.ndarray:
    """Angle between the network's estimate on each crop and on its mirror image (mirrored back)."""
    if not boxes:
        return np.zeros(0)
    crops = np.stack([crop_depth(depth_mm, b, mode=estimator.crop_mode) for b in boxes])
    plain = estimator.predict_crops(crops, flip_tta=False)
    mirrored = -estimator.predict_crops(np.ascontiguousarray(crops[:, :, ::-1]), flip_tta=False)
    return np.abs(wrap_angle(plain - mirrored))


def tracks(frames: Sequence[SeenFrame]) -> dict[tuple[int, str], list[Seen]]:
    """(scene, true id) -> that person's matched detections in frame order (perfect association)."""
    out: dict[tuple[int, str], list[Seen]] = defaultdict(list)
    for f in frames:
        for s in f.people:
            if s.truth_id is not None:
                out[(f.scene, s.truth_id)].append(s)
    return out


def vote_thetas(thetas: Sequence[float], weights: Sequence[float]) -> list[float]:
    """Each angle more than 90 deg from the weighted circular mean of the whole sequence, turned by
    180 deg (a sequence with a zero mean vector is left as it is)."""
    th, w = np.asarray(thetas, float), np.asarray(weights, float)
    mean = np.array([np.sum(w * np.cos(th)), np.sum(w * np.sin(th))])
    if not np.linalg.norm(mean) > 0:
        return th.tolist()
    m = np.arctan2(mean[1], mean[0])
    return [float(wrap_angle(t + np.pi)) if abs(float(wrap_angle(t - m))) > FLIP else float(t) for t in th]


def flip_persistence(flags_per_track: Sequence[Sequence[bool]]) -> dict[str, int]:
    """Flipped person-frames classed by their track: ``isolated`` (the only flipped frame of a track
    of >= 2 frames), ``minority`` (other tracks with fewer than half flipped), ``half``, and
    ``majority`` (more than half flipped, so a vote over the track makes them worse, not better);
    ``single`` for one-frame tracks. ``frames`` and ``flipped`` are the totals."""
    out = {"frames": 0, "flipped": 0, "single": 0, "isolated": 0, "minority": 0, "half": 0, "majority": 0}
    for flags in flags_per_track:
        n, k = len(flags), int(sum(bool(f) for f in flags))
        out["frames"] += n
        out["flipped"] += k
        if k == 0:
            continue
        if n == 1:
            out["single"] += k
        elif 2 * k > n:
            out["majority"] += k
        elif 2 * k == n:
            out["half"] += k
        else:
            out["isolated" if k == 1 else "minority"] += k
    return out


def counterfactual(name: str, frames: Sequence[SeenFrame]) -> list[list[Seen]]:
    """Each frame's people as the counterfactual ``name`` sees them."""
    from dataclasses import replace

    if name == "track-vote":
        voted: dict[int, float] = {}
        for seq in tracks(frames).values():
            weights = [1.0 / (1e-3 + s.tta_disagreement) for s in seq]
            for s, t in zip(seq, vote_thetas([s.theta for s in seq], weights)):
                voted[id(s)] = t
        return [[replace(s, theta=voted.get(id(s), s.theta)) for s in f.people] for f in frames]
    edit: Callable[[Seen], Seen | None]
    if name == "network":
        edit = lambda s: s  # noqa: E731
    elif name == "unflip":
        edit = lambda s: replace(s, theta=float(wrap_angle(s.theta + np.pi))) if s.flipped else s  # noqa: E731
    elif name == "true-theta":
        edit = lambda s: replace(s, theta=s.true_theta) if s.truth_id else s  # noqa: E731
    elif name == "true-pos":
        edit = lambda s: replace(s, x=s.true_x, y=s.true_y) if s.truth_id else s  # noqa: E731
    elif name == "no-fp":
        edit = lambda s: s if s.truth_id else None  # noqa: E731
    else:
        raise ValueError(f"unknown counterfactual {name!r} (known: {', '.join(COUNTERFACTUALS)})")
    return [[e for e in map(edit, f.people) if e is not None] for f in frames]


def identity(f: SeenFrame, k: int) -> tuple:
    """The true identity of a frame's k-th person (false positives: their own per-frame identity)."""
    s = f.people[k]
    return (f.scene, s.truth_id) if s.truth_id is not None else (f.index, f"fp{k}")


def temporal_groups(name: str, frames: Sequence[SeenFrame], grouper) -> list[tuple]:
    """Each frame's groups (in per-frame ids ``p<k>``) from a grouper that remembers earlier frames."""
    from services.grouper.growl.grouping import group_labels

    out: list[tuple] = []
    ema: dict[frozenset, float] = {}
    history: list[tuple[frozenset, frozenset]] = []  # (partition in identities, identities seen)
    for f in frames:
        ids = [f"p{k}" for k in range(len(f.people))]
        who = [identity(f, k) for k in range(len(f.people))]
        frame = Frame(f"demo_{f.index}", tuple(Person(ids[k], s.x, s.y, s.theta) for k, s in enumerate(f.people)))
        groups: tuple[tuple[str, ...], ...]
        if name == "pair-ema":
            if len(ids) < 2:
                ema, groups = {}, ()
            else:
                link = grouper.link_probabilities(frame)
                now = {}
                for a in range(len(ids)):
                    for b in range(a + 1, len(ids)):
                        key = frozenset((who[a], who[b]))
                        v = link[a, b] if key not in ema else (1 - EMA_ALPHA) * ema[key] + EMA_ALPHA * link[a, b]
                        now[key] = link[a, b] = link[b, a] = v
                ema = now
                labels = group_labels(link, grouper.threshold_used, grouper.growl_config.grouping)
                clusters = (tuple(ids[k] for k in range(len(ids)) if labels[k] == c) for c in sorted(set(labels.tolist())))
                groups = tuple(g for g in clusters if len(g) >= 2)
        elif name == "partition-vote":
            current = grouper.predict(frame) if len(ids) >= 2 else ()
            part = frozenset(frozenset(who[int(m[1:])] for m in g) for g in current)
            history = [*history, (part, frozenset(who))][-VOTE_FRAMES:]
            present = frozenset(who)
            votes: dict[frozenset, int] = defaultdict(int)
            for p, seen in history:
                if present <= seen:
                    votes[frozenset(g for g in (frozenset(m for m in grp if m in present) for grp in p) if len(g) >= 2)] += 1
            best = max(votes.values())
            choice = part if votes[part] == best else max(votes, key=lambda partition: votes[partition])
            name_of = {w: ids[k] for k, w in enumerate(who)}
            groups = tuple(sorted(tuple(sorted((name_of[m] for m in g), key=lambda i: int(i[1:]))) for g in choice))
        else:
            raise ValueError(f"unknown temporal grouper {name!r} (known: {', '.join(TEMPORAL_GROUPERS)})")
        out.append(groups)
    return out


def score(
    frames: Sequence[SeenFrame], people: Sequence[Sequence[Seen]], chain: OfflineChain, given_groups: Sequence | None = None
) -> dict:
    """Setti F1 of each frame's ``people`` grouped by the chain's grouper step (or ``given_groups``)."""
    truths, found, flips, n = [], [], 0, 0
    for j, (f, ps) in enumerate(zip(frames, people)):
        ids = [f"p{k}" for k in range(len(ps))]
        if given_groups is not None:
            groups = given_groups[j]
        else:
            msg = People("demo", f.index, f.index, tuple(PersonEntry(ids[k], s.x, s.y, s.theta) for k, s in enumerate(ps)))
            groups = chain.group_people(msg).member_groups()
        truths.append(f.truth_groups)
        found.append(relabel(groups, {ids[k]: s.box for k, s in enumerate(ps)}, f.truth_boxes))
        flips += sum(s.flipped for s in ps)
        n += sum(s.truth_id is not None for s in ps)
    sc = score_frames(truths, found)
    return {
        "f1": round(sc.f1, 3),
        "precision": round(sc.precision, 3),
        "recall": round(sc.recall, 3),
        "flip_rate": round(flips / n, 3) if n else None,
    }


def detection_summary(frames: Sequence[SeenFrame]) -> dict:
    truth = sum(len(f.truth_boxes) for f in frames)
    matched = sum(s.truth_id is not None for f in frames for s in f.people)
    placed = sum(len(f.people) for f in frames)
    err = [np.hypot(s.x - s.true_x, s.y - s.true_y) for f in frames for s in f.people if s.truth_id]
    partial = sum(s.truth_id is None and s.missed_iou >= 0.3 for f in frames for s in f.people)
    return {
        "true_people": truth,
        "missed": truth - matched,
        "false_positives": placed - matched,
        "partial_boxes": partial,
        "position_error_median_m": round(float(np.median(err)), 3) if err else None,
    }


def measure(seeds: Sequence[int], detectors: Sequence[str]) -> dict:
    torch.set_num_threads(1)
    estimator, grouper = OrientationModel.load(), make_method("growl")
    report: dict = {"seeds": list(seeds), "detectors": {}}
    for det in detectors:
        chain = build_chain(make_backend(det), estimator, "growl", grouper)
        per_seed = {s: perceive_seed(s, chain) for s in seeds}
        rows = {c: [score(fr, counterfactual(c, fr), chain) for fr in per_seed.values()] for c in COUNTERFACTUALS}
        for t in TEMPORAL_GROUPERS:
            rows[t] = [score(fr, [f.people for f in fr], chain, temporal_groups(t, fr, grouper)) for fr in per_seed.values()]
        all_frames = [f for fr in per_seed.values() for f in fr]
        persistence = flip_persistence([[s.flipped for s in seq] for fr in per_seed.values() for seq in tracks(fr).values()])
        flipped = [s.tta_disagreement for f in all_frames for s in f.people if s.flipped]
        kept = [s.tta_disagreement for f in all_frames for s in f.people if s.truth_id and not s.flipped]
        report["detectors"][det] = {
            "counterfactuals": {
                c: {"per_seed": r, "mean_f1": round(float(np.mean([x["f1"] for x in r])), 3)} for c, r in rows.items()
            },
            "flip_persistence": persistence,
            "tta_disagreement_median_deg": {
                "flipped": round(float(np.degrees(np.median(flipped))), 1) if flipped else None,
                "not_flipped": round(float(np.degrees(np.median(kept))), 1) if kept else None,
            },
            "detection": detection_summary(all_frames),
        }
    return report


def as_markdown(report: dict) -> list[str]:
    seeds = report["seeds"]
    lines = [
        f"| detector | counterfactual | {' | '.join(f'seed {s}' for s in seeds)} | mean F1 @2/3 |",
        f"| --- | --- | {' | '.join('---' for _ in seeds)} | --- |",
    ]
    for det, r in report["detectors"].items():
        for c, v in r["counterfactuals"].items():
            lines.append(f"| {det} | {c} | {' | '.join(format(x['f1'], '.3f') for x in v['per_seed'])} | {v['mean_f1']:.3f} |")
    lines.append("")
    for det, r in report["detectors"].items():
        p, d, t = r["flip_persistence"], r["detection"], r["tta_disagreement_median_deg"]
        lines.append(
            f"- {det} detector: {d['true_people']} true person-frames, {d['missed']} missed, {d['false_positives']} false "
            f"positives ({d['partial_boxes']} of them boxes of a missed true person with IoU 0.3-0.5), "
            f"median position error {d['position_error_median_m']} m; {p['flipped']} of {p['frames']} matched "
            f"person-frames flipped (> 90 deg): {p['majority']} in tracks flipped in most of their frames, {p['half']} in "
            f"half, {p['minority']} in a minority (>= 2 flipped), {p['isolated']} isolated, {p['single']} in one-frame tracks; "
            f"median flip-TTA disagreement {t['flipped']} deg (flipped) vs {t['not_flipped']} deg (not flipped)."
        )
    return lines


def _gain(r: dict, name: str, seed_index: int | None = None) -> float:
    """F1 of counterfactual ``name`` minus the chain's own (``network``), mean over seeds or one seed."""
    c, base = r["counterfactuals"][name], r["counterfactuals"]["network"]
    if seed_index is None:
        return c["mean_f1"] - base["mean_f1"]
    return c["per_seed"][seed_index]["f1"] - base["per_seed"][seed_index]["f1"]


def findings(report: dict) -> list[str]:
    """What the table says, read off the report (so a rerun cannot leave stale prose behind)."""
    lines = []
    for det, r in report["detectors"].items():
        memory = ", ".join(
            f"`{m}` {_gain(r, m):+.3f} (seed {report['seeds'][0]}: {_gain(r, m, 0):+.3f})" for m in ("pair-ema", "partition-vote")
        )
        removed = sorted(("unflip", "true-pos", "no-fp"), key=lambda m: -_gain(r, m))
        losses = ", ".join(f"`{m}` {_gain(r, m):+.3f}" for m in removed)
        lines.append(
            f"- {det} detector: remembering earlier frames changes the mean F1 by {memory}; removing one "
            f"error source, largest gain first: {losses}."
        )
    return lines


SECTION_SEEDS, SECTION_DETECTORS = [7, 0, 1, 2], ["depth", "truth"]


def demo_losses_data() -> dict:
    """Builder of the ``demo-losses`` section: seeds 7, 0, 1, 2, depth and truth detectors."""
    return measure(SECTION_SEEDS, SECTION_DETECTORS)


def demo_losses_section(data: dict) -> str:
    """The docs/RESULTS.md section, rendered from :func:`demo_losses_data`'s report only."""
    seeds, detectors = " ".join(str(s) for s in data["seeds"]), " ".join(data["detectors"])
    return "\n".join(
        [
            "## Demo scenario: where the F1 is lost (counterfactuals) and flip persistence",
            "",
            "The demo-accuracy chain, regrouped with one error source removed at a time (see the module",
            "docstring of `benchmarks/bench_demo_losses.py`). `track-vote` is the upper bound of a temporal",
            "orientation filter (true identities, whole-scene vote): flips mostly persist through a person's",
            "scene (the pose hardly changes between frames, so the network repeats its mistake), so a vote",
            "cannot remove them. `pair-ema` / `partition-vote` are the grouper remembering earlier frames (true",
            "identities too).",
            "",
            *findings(data),
            "",
            *as_markdown(data),
            "",
            f"    python -m benchmarks.bench_demo_losses --seeds {seeds} --detector {detectors}",
            "",
        ]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[7, 0, 1, 2])
    ap.add_argument("--detector", nargs="+", choices=("depth", "truth"), default=["depth"])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    report = measure(args.seeds, args.detector)
    if args.json:
        print(json.dumps(report, indent=1))
        return
    print(f"demo scenario, frames {WINDOW.start}..{WINDOW.stop - 1}, bundled orientation and GROWL models")
    print("\n".join(as_markdown(report)))


if __name__ == "__main__":
    main()
