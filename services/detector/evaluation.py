"""Scoring a detector on synthetic scenes: recall and precision at an IoU threshold.

Matching is greedy by detection score (PASCAL style): each detection takes the unmatched truth box
with the highest IoU >= ``iou``. Truth boxes are the visible people (``SyntheticFrame.boxes``).
A detection that matches no truth box but overlaps a person too occluded to count (some pixels
visible, fewer than the label threshold) (at least half of the detection inside that person's
unoccluded box) is ignored rather than counted as a false positive.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from common.detection import Detection, box_iou
from common.synthetic import SyntheticFrame, synthetic_scene
from common.synthetic.render import render
from services.detector.backends.base import DetectorBackend
from services.detector.step import detect_people


@dataclass
class DetectionScore:
    """Totals over frames; ``ms_per_frame`` is the median detector time."""

    true_positives: int = 0
    false_positives: int = 0
    false_negatives: int = 0
    frames: int = 0
    times_ms: list[float] = field(default_factory=list)

    @property
    def recall(self) -> float:
        n = self.true_positives + self.false_negatives
        return self.true_positives / n if n else 0.0

    @property
    def precision(self) -> float:
        n = self.true_positives + self.false_positives
        return self.true_positives / n if n else 0.0

    @property
    def ms_per_frame(self) -> float:
        return float(np.median(self.times_ms)) if self.times_ms else 0.0

    def as_dict(self) -> dict:
        return {
            "recall": round(self.recall, 4),
            "precision": round(self.precision, 4),
            "true_positives": self.true_positives,
            "false_positives": self.false_positives,
            "false_negatives": self.false_negatives,
            "frames": self.frames,
            "ms_per_frame": round(self.ms_per_frame, 2),
        }


def match_frame(
    detections: Sequence[Detection], truth: Mapping[str, Sequence[float]], ignore: Sequence[Sequence[float]], iou: float
) -> tuple[int, int, int, list[tuple[int, str]]]:
    """(tp, fp, fn, matches as (detection index, truth id)) for one frame."""
    order = sorted(range(len(detections)), key=lambda i: -detections[i].score)
    free = dict(truth)
    tp = fp = 0
    matches = []
    for i in order:
        box = detections[i].box
        best, best_id = iou, None
        for tid, tbox in free.items():
            o = box_iou(box, tbox)
            if o >= best:
                best, best_id = o, tid
        if best_id is not None:
            tp += 1
            matches.append((i, best_id))
            del free[best_id]
        elif not any(_inside_fraction(box, b) >= 0.5 for b in ignore):
            fp += 1
    return tp, fp, len(free), matches


def _inside_fraction(box, region) -> float:
    """Fraction of ``box``'s area inside ``region``."""
    ix = max(0.0, min(box[2], region[2]) - max(box[0], region[0]))
    iy = max(0.0, min(box[3], region[3]) - max(box[1], region[1]))
    area = (box[2] - box[0]) * (box[3] - box[1])
    return ix * iy / area if area > 0 else 0.0


def ignore_boxes(frame: SyntheticFrame) -> list[tuple[float, float, float, float]]:
    """Boxes of people with some, but too few, visible pixels (rendered alone to get the box)."""
    out = []
    for a in frame.actors:
        if a.id not in frame.boxes and frame.visible_px.get(a.id, 0) > 0:
            alone = render([a], frame.camera, np.random.default_rng(0), noise=False, min_visible_px=1, scale=0.5)
            if a.id in alone.boxes:
                out.append(alone.boxes[a.id])
    return out


def evaluation_scenes(n: int, seed: int, **options) -> Iterable[SyntheticFrame]:
    """The ``n`` synthetic scenes with seeds ``seed``, ``seed + 1``, ..."""
    for k in range(n):
        yield synthetic_scene(seed + k, **options)


def evaluate_backend(backend: DetectorBackend, scenes: Iterable[SyntheticFrame], iou: float = 0.4) -> DetectionScore:
    score = DetectionScore()
    for frame in scenes:
        truth = dict(frame.boxes)
        t0 = time.perf_counter()
        dets = detect_people(backend, frame.rgb, frame.depth_mm, frame.camera, truth_boxes=truth)
        score.times_ms.append((time.perf_counter() - t0) * 1000.0)
        tp, fp, fn, _ = match_frame(dets, truth, ignore_boxes(frame), iou)
        score.true_positives += tp
        score.false_positives += fp
        score.false_negatives += fn
        score.frames += 1
    return score
