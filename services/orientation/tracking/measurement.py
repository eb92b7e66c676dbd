"""The measured people a tracker reads per frame, and the checks that keep bad ones out.

A measurement is a person found in one frame: floor position (m), facing (rad CCW from +x),
optionally a confidence in [0, 1] and an id from whoever measured it. The trackers never raise on a
bad measurement: ``screen`` drops what cannot be used and says why, one reason string each, so that
a service logs the cause and keeps running.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

from common.colour_signature import SIGNATURE_SIZE, check_signature

# A floor position farther than this from the origin (m) is a corrupt value, not a person: dropped,
# so that the squares in the gating never overflow.
MAX_ABS_COORDINATE_M = 1.0e5


@dataclass(frozen=True)
class MeasuredPerson:
    """One person measured in one frame (coordinates in the frame the tracker runs in)."""

    x: float
    y: float
    theta: float
    confidence: float | None = None
    external_id: str | None = None
    # The detection box touches the image's left or right border (``box_at_image_edge``): the person
    # is cut off, and the placement, taken from the visible part, lies toward the image's middle.
    at_image_edge: bool = False
    # Height of the top of the person's box above the floor, m (``appearance.head_height_m``), or None.
    height_m: float | None = None
    # Clothing colours (``common.colour_signature``: 6 numbers in [0, 1], NaN where not seen), or None.
    colours: tuple[float, ...] | None = None


def box_at_image_edge(box: tuple[float, ...] | list[float], image_width: float, edge_px: float) -> bool:
    """Whether a detection box ``(x1, y1, x2, y2)`` (pixels) lies within ``edge_px`` of the left or
    right border of an image ``image_width`` pixels wide (a person partly outside the image)."""
    return bool(box[0] <= edge_px or box[2] >= image_width - edge_px)


class ScreenedMeasurement(NamedTuple):
    """A usable measurement: its index in the frame's list, and what of it may be used (a named
    tuple: one is built per person per frame, and a frozen dataclass costs about three times as much to build)."""

    input_index: int
    x: float
    y: float
    theta: float | None  # None: not finite, the position is still used
    confidence: float  # 1.0 when the measurement gave none
    external_id: str | None
    at_image_edge: bool = False
    height_m: float | None = None  # None: not measured, or not a finite positive number
    colours: tuple[float, ...] | None = None  # None: not measured, or not a valid signature


def _finite(value: object) -> bool:
    """A finite real number (numpy scalars included, bools not)."""
    if type(value) is float:  # the common case first: the abstract-class check below costs ~10x more
        return math.isfinite(value)
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(float(value))


def _valid_signature(values: object) -> bool:
    """The common case, checked quickly: a tuple of ``SIGNATURE_SIZE`` floats in [0, 1] or NaN
    (what ``Detection`` holds); anything else goes through ``check_signature``."""
    return (
        type(values) is tuple
        and len(values) == SIGNATURE_SIZE
        and all(type(v) is float and (0.0 <= v <= 1.0 or v != v) for v in values)
    )


def screen(people: object, stamp_ns: int) -> tuple[list[ScreenedMeasurement], list[str]]:
    """Usable measurements of one frame and a reason for each one dropped or degraded.

    - position (x or y) not a finite number, or beyond ``MAX_ABS_COORDINATE_M``: dropped;
    - theta not finite: kept for the position, facing not used;
    - confidence not a number in [0, 1]: dropped (a tracker cannot guess what was meant);
    - colours not a valid signature (``common.colour_signature.check_signature``): colours ignored;
    - external id that is not a string, or repeated within the frame: every copy loses its id (the
      measurements are kept: which copy the id belongs to cannot be known).
    """
    reasons: list[str] = []
    try:
        items = list(people)  # type: ignore[call-overload]
    except TypeError:
        return [], [
            f"frame {stamp_ns}: people must be a sequence of MeasuredPerson, got {type(people).__name__}: frame treated as empty"
        ]
    kept: list[ScreenedMeasurement] = []
    for i, p in enumerate(items):
        where = f"frame {stamp_ns} measurement {i}"
        if not isinstance(p, MeasuredPerson):
            reasons.append(f"{where}: not a MeasuredPerson ({type(p).__name__}): dropped")
            continue
        if not (_finite(p.x) and _finite(p.y)):
            reasons.append(f"{where}: position ({p.x!r}, {p.y!r}) is not finite: dropped")
            continue
        if max(abs(p.x), abs(p.y)) > MAX_ABS_COORDINATE_M:
            reasons.append(f"{where}: position ({p.x!r}, {p.y!r}) is beyond {MAX_ABS_COORDINATE_M:g} m: dropped")
            continue
        theta: float | None = float(p.theta) if _finite(p.theta) else None
        if theta is None:
            reasons.append(f"{where}: theta {p.theta!r} is not finite: position used, facing ignored")
        confidence = 1.0
        if p.confidence is not None:
            if not (_finite(p.confidence) and 0.0 <= p.confidence <= 1.0):
                reasons.append(f"{where}: confidence {p.confidence!r} is not in [0, 1]: dropped")
                continue
            confidence = float(p.confidence)
        ext = p.external_id
        if ext is not None and not isinstance(ext, str):
            reasons.append(f"{where}: external id {ext!r} is not a string: id ignored")
            ext = None
        height = float(p.height_m) if p.height_m is not None and _finite(p.height_m) and p.height_m > 0 else None
        colours = p.colours
        if colours is not None and not _valid_signature(colours):
            try:
                colours = check_signature(colours, f"{where}: colours")  # names what is wrong
            except (TypeError, ValueError) as exc:
                reasons.append(f"{exc}: colours ignored")
                colours = None
        kept.append(
            ScreenedMeasurement(i, float(p.x), float(p.y), theta, confidence, ext, bool(p.at_image_edge), height, colours)
        )
    counts: dict[str, int] = {}
    for m in kept:
        if m.external_id is not None:
            counts[m.external_id] = counts.get(m.external_id, 0) + 1
    duplicated = sorted(k for k, c in counts.items() if c > 1)
    if duplicated:
        for ext in duplicated:
            idx = [m.input_index for m in kept if m.external_id == ext]
            reasons.append(f"frame {stamp_ns}: external id {ext!r} appears in measurements {idx}: id ignored on all of them")
        dup = set(duplicated)
        kept = [m._replace(external_id=None) if m.external_id in dup else m for m in kept]
    return kept, reasons
