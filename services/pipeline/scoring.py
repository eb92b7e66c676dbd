"""The offline chain scored on synthetic scenes: ``detected`` and ``all`` Setti F1.

For each scene the chain's placed people are matched to the visible people by their detection
boxes (IoU >= 0.4, as in the detector evaluation), so that each person carries the id of the
person it found (false positives get fresh ids). Two scorings, as the GROWL paper does for RICA-Y:

* ``detected``: ground truth restricted to the people detected (groups re-cut to them, groups
  left with fewer than two members dropped); false positives removed from the prediction. It
  measures the grouping on what the perception delivered.
* ``all``: the full ground truth of visible people; the prediction as is (missed people cannot be
  grouped, false positives may form wrong groups). It measures the whole chain.

The grouping method is fitted (where it tunes anything) on frames produced the same way from
validation scenes with other seeds, never on the scenes scored (``services.pipeline.cli.evaluate``).

Each scene is one independent frame, so the chain runs without person tracking (``build_chain``'s
default, per-frame people ``p0, p1, ...``): a tracker would publish nobody on a scene's only frame
(tracks are published once confirmed). The matching above works on any payload ids, track ids
included, for a chain given ``tracking=``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from common.angles import angle_difference
from common.group_metric import score_frames
from common.messages.people import People
from common.scene import Frame, Person, normalise_groups
from common.synthetic import SyntheticFrame, synthetic_scene
from services.detector.backends.base import DetectorBackend
from services.detector.evaluation import match_frame
from services.grouper.estimator import GroupEstimator
from services.grouper.step_payload import GrouperStep
from services.pipeline.chain import OfflineChain, build_chain
from services.pipeline.frames import camera_frame_of

MATCH_IOU = 0.4


@dataclass
class PerceivedFrame:
    """One scene after perception: the chain's people payload, each of its people's truth id (or
    false-positive id), the placed people as a ``Frame`` in those ids (with the true groups re-cut
    to the detected people), the full truth frame, and which ids are false positives."""

    people: People
    truth_ids: dict[str, str]  # payload person id -> truth id or "fp<k>"
    perceived: Frame
    truth_all: Frame
    false_positive_ids: set[str] = field(default_factory=set)
    orientation_errors_deg: list[float] = field(default_factory=list)
    position_errors_m: list[float] = field(default_factory=list)


def perceive(scene: SyntheticFrame, chain: OfflineChain, seq: int, name: str = "scene") -> PerceivedFrame:
    """``scene`` through the chain's detector and orientation steps, matched to its truth."""
    truth = scene.scene_frame(name)
    msg = chain.perceive(camera_frame_of(scene, seq))
    detections = [p.detection for p in msg.people if p.detection is not None]
    if len(detections) != len(msg.people):
        raise RuntimeError(f"scene {name}: the orientation step returned a person without its detection")
    _, _, _, matches = match_frame(detections, scene.boxes, [], MATCH_IOU)
    id_of = dict(matches)
    actors = {a.id: a for a in scene.actors}
    metric = chain.orient.mode == "metric"
    people, ids, fps, o_err, p_err = [], {}, set(), [], []
    for i, p in enumerate(msg.people):
        pid = id_of.get(i)
        if pid is None:
            pid = f"fp{i}"
            fps.add(pid)
        elif metric:
            a = actors[pid]
            o_err.append(float(np.degrees(abs(angle_difference(p.theta, a.theta)))))
            p_err.append(float(np.hypot(p.x - a.x, p.y - a.y)))
        ids[p.id] = pid
        people.append(Person(pid, p.x, p.y, p.theta))
    detected = {p.id for p in people} - fps
    groups = [[m for m in g if m in detected] for g in truth.groups]
    perceived = Frame(name, tuple(people), normalise_groups(groups))
    return PerceivedFrame(msg, ids, perceived, truth, fps, o_err, p_err)


def perceive_scenes(
    seeds: Iterable[int], backend: DetectorBackend, orientation_model: Any, mode: str = "metric"
) -> list[PerceivedFrame]:
    """The synthetic scenes of ``seeds`` through a perception chain of ``backend`` and the
    ``orientation_model``; each scene's sequence number is its seed, its name ``seed<S>``."""
    chain = build_chain(backend, orientation_model, mode=mode)
    return [perceive(synthetic_scene(s), chain, seq=s, name=f"seed{s}") for s in seeds]


def score_pipeline(frames: Sequence[PerceivedFrame], grouping: GrouperStep | GroupEstimator) -> dict:
    """Setti F1 (T = 2/3 and T = 1) for both scorings, plus perception error summaries.

    Each frame's people payload goes through the grouper's payload step (``grouping``, or one
    built around a grouping method); ``grouping_ms_per_frame`` is that step's mean time.
    """
    group = grouping if isinstance(grouping, GrouperStep) else GrouperStep(str(getattr(grouping, "name", "method")), grouping)
    pred_all, pred_det, truth_all, truth_det = [], [], [], []
    t0 = time.perf_counter()
    found_groups = [group(f.people, 0).member_groups() for f in frames]
    group_ms = (time.perf_counter() - t0) * 1000.0 / max(1, len(frames))
    for f, groups in zip(frames, found_groups):
        in_truth_ids = [[f.truth_ids[m] for m in g] for g in groups]
        pred_all.append(in_truth_ids)
        pred_det.append([[m for m in g if m not in f.false_positive_ids] for g in in_truth_ids])
        truth_all.append(f.truth_all.groups)
        truth_det.append(f.perceived.groups)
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
        "frames": len(frames),
        "people": people,
        "detected": found,
        "false_positives": sum(len(f.false_positive_ids) for f in frames),
        "orientation_mae_deg": round(float(np.mean(o)), 2) if o else None,
        "orientation_median_deg": round(float(np.median(o)), 2) if o else None,
        "position_median_m": round(float(np.median(p)), 3) if p else None,
        "grouping_ms_per_frame": round(group_ms, 2),
    }
    return out
