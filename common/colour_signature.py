"""A person's clothing colours, measured from one RGB-D view: what tells two people apart when
their positions cannot (re-identification after the robot looked away).

The detector measures it (it holds the colour and the depth image together) and sends it with each
detection (``growl.detections``, ``colours``); the orientation service's tracker keeps the recent
ones per track and compares. It lives in ``common/`` because both use the same layout and distance,
and no service may import another's modules.

Layout (``SIGNATURE_SIZE`` = 6 numbers in [0, 1], NaN where a band had too few pixels): the median
red, green and blue of the person's pixels in the upper-body band (rows ``UPPER_BAND`` of the box,
as fractions of its height from the top), then the same in the lower-body band (``LOWER_BAND``).
A pixel is the person's when its depth is within ``DEPTH_TOLERANCE_M`` of the median depth of the
middle third of the box's (own) columns, so that floor, walls and furniture inside the box are left out.
Medians, not means: an arm of another colour or a bag shifts them little. Within one frame
(``frame_signatures``) only the columns of a box that no other box covers are used: the people of a
group stand at about the same depth, side by side, and their boxes overlap; a box with too few
columns of its own gets no signature.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

SIGNATURE_SIZE = 6
UPPER_BAND = (0.20, 0.48)  # torso: below head and shoulders, above the hips
LOWER_BAND = (0.58, 0.88)  # thighs and shins, above the feet
DEPTH_TOLERANCE_M = 0.35  # about a body's depth either side of its middle
MIN_BAND_PIXELS = 24  # fewer sampled person pixels in a band: its colour is unknown (NaN)
MIN_OWN_COLUMNS = 0.4  # fraction of a box's columns that must be its own (no other box there)
_STEP = 2  # every second pixel each way: a quarter of the work, the same medians


def _box_slice(box: Sequence[float], shape: tuple[int, ...]) -> tuple[int, int, int, int]:
    h, w = shape[0], shape[1]
    x0, y0 = max(0, int(math.floor(box[0]))), max(0, int(math.floor(box[1])))
    x1, y1 = min(w, int(math.ceil(box[2]))), min(h, int(math.ceil(box[3])))
    return x0, y0, x1, y1


def box_depth_mm(depth_mm: np.ndarray, box: Sequence[float], columns: np.ndarray | None = None) -> float:
    """Median depth (mm) of the readings in the middle third of the box's columns (of ``columns``,
    the box's own, when given); NaN without any."""
    x0, y0, x1, y1 = _box_slice(box, depth_mm.shape)
    if x1 - x0 < 1 or y1 - y0 < 1:
        return math.nan
    if columns is not None:
        own = np.nonzero(columns[: x1 - x0])[0]
        if len(own) == 0:
            return math.nan
        third = len(own) // 3
        picked = own[third : max(third + 1, 2 * third)]
        middle = depth_mm[y0:y1:_STEP, x0 + picked]
    else:
        depth = depth_mm[y0:y1:_STEP, x0:x1:_STEP]
        third = depth.shape[1] // 3
        middle = depth[:, third : max(third + 1, 2 * third)]
    readings = middle[middle > 0]
    return float(np.median(readings)) if readings.size else math.nan


def measure_signature(
    rgb: np.ndarray, depth_mm: np.ndarray, box: Sequence[float], columns: np.ndarray | None = None
) -> tuple[float, ...]:
    """The ``SIGNATURE_SIZE`` colours of the person in ``box`` (pixels ``x0, y0, x1, y1``, x1/y1
    exclusive) of ``rgb`` (H, W, 3) uint8 and ``depth_mm`` (H, W) uint16 (0: no reading); NaN
    entries where a band has fewer than ``MIN_BAND_PIXELS`` person pixels. ``columns`` (the box's
    width in image columns, bool): only these columns are looked at (default: all)."""
    nan = (math.nan,) * SIGNATURE_SIZE
    centre = box_depth_mm(depth_mm, box, columns)
    x0, y0, x1, y1 = _box_slice(box, depth_mm.shape)
    if not math.isfinite(centre) or x1 - x0 < 2 or y1 - y0 < 4:
        return nan
    depth = depth_mm[y0:y1:_STEP, x0:x1:_STEP]
    person = (depth > 0) & (np.abs(depth.astype(np.float64) - centre) <= 1000.0 * DEPTH_TOLERANCE_M)
    if columns is not None:
        person &= columns[::_STEP][None, : person.shape[1]]
    colour = rgb[y0:y1:_STEP, x0:x1:_STEP]
    rows = depth.shape[0]
    out: list[float] = []
    for lo, hi in (UPPER_BAND, LOWER_BAND):
        r0 = int(lo * rows)
        r1 = max(r0 + 1, int(hi * rows))
        pixels = colour[r0:r1][person[r0:r1]]
        if len(pixels) < MIN_BAND_PIXELS:
            out.extend((math.nan,) * 3)
        else:
            out.extend((np.median(pixels, axis=0) / 255.0).tolist())
    return tuple(float(v) for v in out)


def frame_signatures(rgb: np.ndarray, depth_mm: np.ndarray, boxes: Sequence[Sequence[float]]) -> list[tuple[float, ...] | None]:
    """The signature of each box of one frame, from its columns that no other box covers (a
    neighbour at the same depth would mix in its colours); None where those are fewer than
    ``MIN_OWN_COLUMNS`` of the box's width, or the box's depth is unknown."""
    if rgb.shape[:2] != depth_mm.shape:
        raise ValueError(f"colour image {rgb.shape[:2]} and depth image {depth_mm.shape} differ in size")
    spans = [_box_slice(b, depth_mm.shape) for b in boxes]
    out: list[tuple[float, ...] | None] = []
    for i, (x0, _, x1, _) in enumerate(spans):
        if x1 - x0 < 2:
            out.append(None)
            continue
        own = np.ones(x1 - x0, dtype=bool)
        for j, (o0, _, o1, _) in enumerate(spans):
            if j != i and o0 < x1 and o1 > x0:
                own[max(o0, x0) - x0 : min(o1, x1) - x0] = False
        if own.mean() < MIN_OWN_COLUMNS:
            out.append(None)
            continue
        sig = measure_signature(rgb, depth_mm, boxes[i], None if own.all() else own)
        out.append(None if all(math.isnan(v) for v in sig) else sig)
    return out


def signature_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Colour distance between signatures ``a`` (..., 6) and ``b`` (..., 6), broadcast: the root
    mean square difference over the entries both know; NaN where they share none."""
    diff = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    known = np.isfinite(diff)
    count = known.sum(axis=-1)
    total = np.where(known, diff * diff, 0.0).sum(axis=-1)
    out: np.ndarray = np.where(count > 0, np.sqrt(total / np.maximum(count, 1)), np.nan)
    return out


def check_signature(values: Sequence[float] | None, where: str) -> tuple[float, ...] | None:
    """``values`` as a signature (None stays None); a ``ValueError`` naming ``where`` for the wrong
    length or an entry outside [0, 1] (NaN is allowed: that band was not seen)."""
    if values is None:
        return None
    out = tuple(float(v) for v in values)
    if len(out) != SIGNATURE_SIZE:
        raise ValueError(f"{where}: must have {SIGNATURE_SIZE} entries, got {len(out)}")
    for i, v in enumerate(out):
        if not math.isnan(v) and not 0.0 <= v <= 1.0:
            raise ValueError(f"{where}[{i}]: must be in [0, 1] or NaN, got {v!r}")
    return out
