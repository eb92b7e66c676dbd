"""Setti's group-detection F1 (GCFF ``ff_evalgroups.m``, cardmode 0), the project's canonical metric.

Per frame, singletons are dropped from both the ground truth G and the detection D. A ground-truth
group g is matched by the first detected group d with |g ∩ d| / max(|g|, |d|) >= T. Degenerate frames
follow Setti: D = G = {} gives P = R = 1; D = {} only gives P = 1, R = 0; G = {} only gives P = 0,
R = 1. The dataset score is F1 of the frame-mean precision and the frame-mean recall (not the mean of
per-frame F1, which is reported beside it).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

TWO_THIRDS = 2.0 / 3.0
# Setti compares against 2/3 computed in floating point; an overlap of exactly 2 of 3 must pass.
_EPS = 1e-12


@dataclass(frozen=True)
class FrameScore:
    precision: float
    recall: float
    tp: int
    fp: int
    fn: int
    degenerate: str | None  # None, "both_empty", "no_detection", "no_truth"

    @property
    def f1(self) -> float:
        s = self.precision + self.recall
        return 0.0 if s == 0 else 2 * self.precision * self.recall / s


@dataclass
class GroupScore:
    """Dataset-level score at one threshold T."""

    threshold: float
    precision: float
    recall: float
    f1: float
    mean_frame_f1: float
    frames: int
    degenerate: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {
            "T": self.threshold,
            "precision": self.precision,
            "recall": self.recall,
            "f1": self.f1,
            "mean_frame_f1": self.mean_frame_f1,
            "frames": self.frames,
            "degenerate": dict(self.degenerate),
        }


def _non_singletons(groups: Iterable[Sequence[str]]) -> list[frozenset[str]]:
    return [frozenset(g) for g in groups if len(g) >= 2]


def score_frame(truth: Iterable[Sequence[str]], detected: Iterable[Sequence[str]], threshold: float = TWO_THIRDS) -> FrameScore:
    """Setti's per-frame precision and recall at match threshold ``threshold``."""
    g_list = _non_singletons(truth)
    d_list = _non_singletons(detected)
    if not d_list and not g_list:
        return FrameScore(1.0, 1.0, 0, 0, 0, "both_empty")
    if not d_list:
        return FrameScore(1.0, 0.0, 0, 0, len(g_list), "no_detection")
    if not g_list:
        return FrameScore(0.0, 1.0, 0, len(d_list), 0, "no_truth")
    tp = 0
    for g in g_list:
        for d in d_list:
            if len(g & d) / max(len(g), len(d)) >= threshold - _EPS:
                tp += 1
                break
    return FrameScore(tp / len(d_list), tp / len(g_list), tp, len(d_list) - tp, len(g_list) - tp, None)


def score_frames(
    truths: Sequence[Iterable[Sequence[str]]],
    detections: Sequence[Iterable[Sequence[str]]],
    threshold: float = TWO_THIRDS,
) -> GroupScore:
    """F1 of mean P and mean R over frames, plus the mean per-frame F1 and degenerate-frame counts."""
    if len(truths) != len(detections):
        raise ValueError(f"{len(truths)} ground-truth frames but {len(detections)} detected frames")
    scores = [score_frame(t, d, threshold) for t, d in zip(truths, detections)]
    n = len(scores)
    degenerate = {"both_empty": 0, "no_detection": 0, "no_truth": 0}
    for s in scores:
        if s.degenerate:
            degenerate[s.degenerate] += 1
    if n == 0:
        return GroupScore(threshold, 0.0, 0.0, 0.0, 0.0, 0, degenerate)
    p = sum(s.precision for s in scores) / n
    r = sum(s.recall for s in scores) / n
    f1 = 0.0 if p + r == 0 else 2 * p * r / (p + r)
    return GroupScore(threshold, p, r, f1, sum(s.f1 for s in scores) / n, n, degenerate)
