"""Score live pipeline output against a synthetic frame's ground truth.

The pipeline names people per frame (``p0``, ``p1``, ...) while the truth names the synthetic actors.
``relabel`` matches each output person to a true person by box overlap (greedy, highest IoU first,
IoU >= ``min_iou``) and rewrites the groups in truth ids; unmatched output people keep their own id,
so they count as errors in Setti's metric rather than vanishing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from common.detection import box_iou

Box = Sequence[float]


def match_boxes(found: Mapping[str, Box], truth: Mapping[str, Box], min_iou: float = 0.5) -> dict[str, str]:
    """found id -> truth id, one-to-one, greedy by IoU."""
    pairs = sorted(((box_iou(fb, tb), fid, tid) for fid, fb in found.items() for tid, tb in truth.items()), reverse=True)
    out: dict[str, str] = {}
    used: set[str] = set()
    for iou, fid, tid in pairs:
        if iou < min_iou:
            break
        if fid in out or tid in used:
            continue
        out[fid] = tid
        used.add(tid)
    return out


def relabel(
    groups: Sequence[Sequence[str]], boxes: Mapping[str, Box | None], truth_boxes: Mapping[str, Box], min_iou: float = 0.5
) -> list[list[str]]:
    """``groups`` (in output ids) rewritten in truth ids via box matching."""
    mapping = match_boxes({k: b for k, b in boxes.items() if b is not None}, truth_boxes, min_iou)
    return [[mapping.get(pid, f"unmatched:{pid}") for pid in g] for g in groups]
