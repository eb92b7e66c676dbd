"""One detected person, as every service sees it, and the box overlap all of them compare with.

A ``Detection`` is made by a detector backend, travels in the ``growl.detections`` message, goes
through orientation and placement unchanged (the placed person holds it) and ends in the
``growl.people`` message's ``box`` and ``score`` fields. It lives in ``common/`` because all three
services and the message codecs use it; none of them may import another service's modules.

Units and shapes:

* ``box``: ``(x0, y0, x1, y1)`` in pixels of the full camera frame (float, origin top left, x to
  the right, y down), ``x1``/``y1`` exclusive edges. An empty box (``x1 <= x0`` or ``y1 <= y0``)
  is representable because clipping to the image can produce one; ``detect_people`` drops them.
* ``score``: the backend's confidence, a finite float, higher = surer (in [0, 1] for every
  bundled backend; its meaning is backend-specific, so compare scores of one backend only).
* ``position``: ``(x, y)`` metres on the floor in the robot frame (x forward, y left) where the
  backend measures one (the ``depth`` backend), else ``None``.
* ``colours``: the person's colour signature (``common.colour_signature``: 6 numbers in [0, 1],
  NaN where a band was not seen) where the detector measured one, else ``None``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from common.colour_signature import check_signature

BoxXYXY = tuple[float, float, float, float]


@dataclass(frozen=True)
class Detection:
    """One detected person (see the module docstring for units).

    The constructor turns numbers (numpy scalars included) into plain floats, so that two
    detections with the same values compare equal whatever produced them, and rejects
    non-finite values with a ``ValueError`` naming the field.
    """

    box: BoxXYXY
    score: float
    position: tuple[float, float] | None = None
    colours: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        box = tuple(float(v) for v in self.box)
        if len(box) != 4 or not all(math.isfinite(v) for v in box):
            raise ValueError(f"detection box must be 4 finite numbers (x0, y0, x1, y1) in pixels, got {self.box!r}")
        score = float(self.score)
        if not math.isfinite(score):
            raise ValueError(f"detection score must be a finite number, got {self.score!r}")
        position = None
        if self.position is not None:
            position = tuple(float(v) for v in self.position)
            if len(position) != 2 or not all(math.isfinite(v) for v in position):
                raise ValueError(f"detection position must be 2 finite numbers (x, y) in metres, got {self.position!r}")
        object.__setattr__(self, "box", box)
        object.__setattr__(self, "score", score)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "colours", check_signature(self.colours, "detection colours"))

    @property
    def is_empty(self) -> bool:
        """Whether the box has no area (what clipping to the image can leave)."""
        x0, y0, x1, y1 = self.box
        return not (x1 > x0 and y1 > y0)


def box_iou(a: Sequence[float], b: Sequence[float]) -> float:
    """Intersection over union of two ``(x0, y0, x1, y1)`` boxes; 0 when neither has area."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0
