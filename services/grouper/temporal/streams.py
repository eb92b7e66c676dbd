"""Streams: the frames of a data file cut into runs that a causal filter may carry state across.

A stream is one sequence in file order. The sequence of a frame is the part of its name before
the last ``_`` (``seq1_17`` -> ``seq1``, ``ps_3.2`` -> ``ps``; a name without ``_``, such as
Cocktail Party's time stamps, belongs to the one unnamed sequence). A stream also ends where the
frames stop being consecutive in their file (folds5's validation part is half a fold on each side
of the test fold: two streams), so the filter never carries state over a gap.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from common.scene import Frame


def sequence_of(frame_name: str) -> str:
    """The sequence a frame belongs to: its name up to the last ``_`` ("" without one)."""
    return frame_name.rpartition("_")[0]


def split_streams(frames: Sequence[Frame], positions: Mapping[int, int] | None = None) -> list[list[Frame]]:
    """``frames`` (in time order) as streams: a new stream where the sequence changes or, when
    ``positions`` maps ``id(frame)`` to its index in the file, where that index is not the last + 1."""
    streams: list[list[Frame]] = []
    last_seq: str | None = None
    last_pos: int | None = None
    for f in frames:
        seq = sequence_of(f.frame)
        pos = positions.get(id(f)) if positions is not None else None
        gap = pos is not None and last_pos is not None and pos != last_pos + 1
        if not streams or seq != last_seq or gap:
            streams.append([])
        streams[-1].append(f)
        last_seq, last_pos = seq, pos
    return streams
