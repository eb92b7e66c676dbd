"""GROWL's published F1 scorer, reproduced with its quirks — only to show how the paper's numbers arise.

This is NOT the project's metric (that is ``common.group_metric``, Setti's). It mimics
``growl_test_code.py`` of d4rkspir1t/GROWL_public as described in docs/REFERENCES.md §1.7, except that
predicted pair labels become clusters by connected components (§1.10) instead of star labelling.

Per frame:

* Ground-truth singletons are ignored. A frame with no ground-truth group, or whose last person
  (GROWL's highest node index) is a ground-truth singleton, is skipped — GROWL's scipy shape
  inference fails there and the frame silently drops out.
* Predicted clusters are the detected groups of >= 2 people (a person with no predicted edge is
  GROWL's label -1).
* For each ground-truth group G, the cluster P with the largest overlap |G ∩ P| is chosen (the first
  one wins ties). If no cluster overlaps G, G is skipped — it is not a false negative. The chosen P
  is marked used whatever the verdict. TP iff |G ∩ P| / |G| >= 2/3, else FN. The size of P is never
  checked and one P may serve several ground-truth groups.
* FP = number of clusters never chosen.
* P = TP / (TP + FP), R = TP / (TP + FN), each 0 when its denominator is 0; F1 = 2PR / (P + R), but
  **0.01** when P + R = 0.

The dataset score is the **mean of per-frame F1** (and of P and R) over the frames not skipped.
Consequence: "everyone in one group" scores 1.0.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from common.group_metric import TWO_THIRDS
from common.pair_graph import groups_from_adjacency

_EPS = 1e-12
F1_FLOOR = 0.01  # GROWL writes 0.01, not 0, when P + R = 0


@dataclass(frozen=True)
class CompatFrameScore:
    precision: float
    recall: float
    f1: float
    tp: int
    fp: int
    fn: int
    skipped_truth_groups: int  # GT groups no cluster overlapped (dropped, not FN)


@dataclass
class CompatScore:
    """Dataset-level GROWL-compatible score: means of per-frame values over scored frames."""

    threshold: float
    precision: float
    recall: float
    f1: float
    frames: int
    skipped_frames: dict[str, int]

    def as_dict(self) -> dict:
        return {
            "T": self.threshold,
            "precision": self.precision,
            "recall": self.recall,
            "f1": self.f1,
            "frames": self.frames,
            "skipped_frames": dict(self.skipped_frames),
        }


def skip_reason(truth: Iterable[Sequence[str]], ids: Sequence[str] | None) -> str | None:
    """Why GROWL's code would skip this frame, or ``None`` if it scores it."""
    groups = [g for g in truth if len(g) >= 2]
    if not groups:
        return "no_truth_group"
    if ids:
        grouped = {m for g in groups for m in g}
        if ids[-1] not in grouped:
            return "last_person_singleton"
    return None


def score_frame(
    truth: Iterable[Sequence[str]], detected: Iterable[Sequence[str]], threshold: float = TWO_THIRDS
) -> CompatFrameScore:
    """GROWL's per-frame P, R, F1 (the frame is assumed not skipped; see ``skip_reason``)."""
    g_list = [frozenset(g) for g in truth if len(g) >= 2]
    clusters = [frozenset(d) for d in detected if len(d) >= 2]
    used = [False] * len(clusters)
    tp = fn = dropped = 0
    for g in g_list:
        best, best_overlap = -1, 0
        for k, p in enumerate(clusters):
            overlap = len(g & p)
            if overlap > best_overlap:  # strictly larger: the first cluster wins ties
                best, best_overlap = k, overlap
        if best < 0:
            dropped += 1
            continue
        used[best] = True
        if best_overlap / len(g) >= threshold - _EPS:
            tp += 1
        else:
            fn += 1
    fp = used.count(False)
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = F1_FLOOR if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return CompatFrameScore(precision, recall, f1, tp, fp, fn, dropped)


def score_frames(
    truths: Sequence[Iterable[Sequence[str]]],
    detections: Sequence[Iterable[Sequence[str]]],
    ids: Sequence[Sequence[str]] | None = None,
    threshold: float = TWO_THIRDS,
) -> CompatScore:
    """Mean per-frame P, R and F1 over the frames GROWL's code would score.

    Args:
        truths, detections: groups per frame.
        ids: the people of each frame in order (to apply the last-person-singleton skip); ``None``
            applies only the no-ground-truth-group skip.
    """
    if len(truths) != len(detections):
        raise ValueError(f"{len(truths)} ground-truth frames but {len(detections)} detected frames")
    if ids is not None and len(ids) != len(truths):
        raise ValueError(f"{len(truths)} ground-truth frames but {len(ids)} id lists")
    skipped = {"no_truth_group": 0, "last_person_singleton": 0}
    scores = []
    for k, (t, d) in enumerate(zip(truths, detections)):
        t = list(t)
        reason = skip_reason(t, None if ids is None else ids[k])
        if reason:
            skipped[reason] += 1
            continue
        scores.append(score_frame(t, d, threshold))
    n = len(scores)
    if n == 0:
        return CompatScore(threshold, 0.0, 0.0, 0.0, 0, skipped)
    return CompatScore(
        threshold,
        sum(s.precision for s in scores) / n,
        sum(s.recall for s in scores) / n,
        sum(s.f1 for s in scores) / n,
        n,
        skipped,
    )


def clusters_from_pair_labels(ids: Sequence[str], pair_labels: np.ndarray) -> tuple[tuple[str, ...], ...]:
    """Clusters from GROWL-style (possibly asymmetric) 0/1 pair labels, by connected components."""
    return groups_from_adjacency(ids, np.asarray(pair_labels) > 0)
