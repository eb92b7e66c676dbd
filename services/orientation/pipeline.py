"""The offline end-to-end check: synthetic scene -> detector -> orientation -> placement -> groups.

For each scene the detections are matched to the visible people (IoU >= 0.4, as in the detector
evaluation), so that each placed person carries the id of the person it found (false positives get
fresh ids). Two scorings, as the GROWL paper does for RICA-Y:

* ``detected``: ground truth restricted to the people detected (groups re-cut to them, groups
  left with fewer than two members dropped); false positives removed from the prediction. It
  measures the grouping on what the perception delivered.
* ``all``: the full ground truth of visible people; the prediction as is (missed people cannot be
  grouped, false positives may form wrong groups). It measures the whole chain.

The grouping method is fitted (where it tunes anything) on frames produced the same way from
validation scenes with other seeds, never on the scenes scored.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from common.group_metric import score_frames
from common.scene import Frame, Person, normalise_groups
from common.synthetic import SyntheticFrame, synthetic_scene
from services.detector.backends.base import Detection, DetectorBackend
from services.detector.evaluation import match_frame
from services.detector.step import detect_people
from services.orientation.step import orient_and_place


@dataclass
class PerceivedFrame:
    """One scene after perception: the placed people as a ``Frame`` (with the true groups re-cut
    to the detected people), the full truth frame, and which ids are false positives."""

    perceived: Frame
    truth_all: Frame
    false_positive_ids: set[str] = field(default_factory=set)
    orientation_errors_deg: list[float] = field(default_factory=list)
    position_errors_m: list[float] = field(default_factory=list)


def perceive(scene: SyntheticFrame, backend: DetectorBackend, estimator, mode: str = "metric", name: str = "scene") -> PerceivedFrame:
    truth = scene.scene_frame(name)
    dets = detect_people(backend, scene.rgb, scene.depth_mm, scene.camera, truth_boxes=scene.boxes)
    placed = orient_and_place(scene.depth_mm, dets, scene.camera, estimator, mode=mode)
    # placement may leave out detections without depth; match what was placed
    _, _, _, matches = match_frame([Detection(p.box, 1.0) for p in placed], scene.boxes, [], 0.4)
    id_of = {i: pid for i, pid in matches}
    actors = {a.id: a for a in scene.actors}
    people, fps, o_err, p_err = [], set(), [], []
    for i, p in enumerate(placed):
        pid = id_of.get(i)
        if pid is None:
            pid = f"fp{i}"
            fps.add(pid)
        elif mode == "metric":
            a = actors[pid]
            o_err.append(float(np.degrees(abs((p.theta - a.theta + np.pi) % (2 * np.pi) - np.pi))))
            p_err.append(float(np.hypot(p.x - a.x, p.y - a.y)))
        people.append(Person(pid, p.x, p.y, p.theta))
    detected = {p.id for p in people} - fps
    groups = [[m for m in g if m in detected] for g in truth.groups]
    perceived = Frame(name, tuple(people), normalise_groups(groups))
    return PerceivedFrame(perceived, truth, fps, o_err, p_err)


def perceive_scenes(seeds: Iterable[int], backend: DetectorBackend, estimator, mode: str = "metric") -> list[PerceivedFrame]:
    return [perceive(synthetic_scene(s), backend, estimator, mode, name=f"seed{s}") for s in seeds]


def score_pipeline(frames: Sequence[PerceivedFrame], method) -> dict:
    """Setti F1 (T = 2/3 and T = 1) for both scorings, plus perception error summaries."""
    pred_all, pred_det, truth_all, truth_det = [], [], [], []
    t0 = time.perf_counter()
    for f in frames:
        groups = method.predict(f.perceived)
        pred_all.append(groups)
        pred_det.append([[m for m in g if m not in f.false_positive_ids] for g in groups])
        truth_all.append(f.truth_all.groups)
        truth_det.append(f.perceived.groups)
    group_ms = (time.perf_counter() - t0) * 1000.0 / max(1, len(frames))
    out: dict = {}
    for label, truths, preds in (("detected", truth_det, pred_det), ("all", truth_all, pred_all)):
        for t_name, t in (("T2/3", 2.0 / 3.0), ("T1", 1.0)):
            s = score_frames(truths, preds, threshold=t)
            out[f"{label}_{t_name}"] = {"f1": round(s.f1, 4), "precision": round(s.precision, 4), "recall": round(s.recall, 4)}
    o = [e for f in frames for e in f.orientation_errors_deg]
    p = [e for f in frames for e in f.position_errors_m]
    people = sum(len(f.truth_all.people) for f in frames)
    found = sum(len(f.perceived.people) - len(f.false_positive_ids) for f in frames)
    out["perception"] = {
        "frames": len(frames), "people": people, "detected": found,
        "false_positives": sum(len(f.false_positive_ids) for f in frames),
        "orientation_mae_deg": round(float(np.mean(o)), 2) if o else None,
        "orientation_median_deg": round(float(np.median(o)), 2) if o else None,
        "position_median_m": round(float(np.median(p)), 3) if p else None,
        "grouping_ms_per_frame": round(group_ms, 2),
    }
    return out
