"""The time checks a tracker runs on each frame's stamp before it touches its tracks.

Time comes only from the frames' stamps (ns), never from the wall clock, so that a replay gives the
same tracks as the live run. Three cases are not a normal step:

- a stamp that is not an integer: the frame is skipped;
- a stamp not newer than the last one (a late or repeated message): the frame is skipped, since
  tracks cannot be moved backwards and re-measuring the same instant would count a hit twice;
- a stamp newer by more than ``max_time_jump_s`` (the stream paused, a replay restarted): the
  tracks are reset, since predictions over such a gap mean nothing.

The person trackers (orientation service) and the group tracker (grouper) both use it, so it lives in
``common``.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Literal

NS_PER_S = 1_000_000_000

Action = Literal["first", "step", "skip", "reset"]


@dataclass(frozen=True)
class ClockVerdict:
    """What to do with a frame: ``first`` (no earlier frame), ``step`` by ``dt_s``, ``skip`` or ``reset``.

    ``stamp_ns`` is the frame's stamp as a Python int (a numpy integer is accepted), 0 when skipped
    for not being an integer.
    """

    action: Action
    dt_s: float
    reason: str | None
    stamp_ns: int = 0


class FrameClock:
    """Remembers the last accepted stamp and judges the next one."""

    def __init__(self, max_time_jump_s: float, tracks: str = "tracks") -> None:
        self.max_time_jump_s = max_time_jump_s
        self.tracks = tracks  # what a reset reason says is reset, e.g. "group tracks"
        self.last_stamp_ns: int | None = None

    def advance(self, stamp_ns: object) -> ClockVerdict:
        """Judge ``stamp_ns`` and, unless the frame is skipped, make it the last stamp."""
        if not isinstance(stamp_ns, numbers.Integral) or isinstance(stamp_ns, bool):
            return ClockVerdict("skip", 0.0, f"frame stamp {stamp_ns!r} is not an integer (ns): frame skipped")
        stamp_ns = int(stamp_ns)
        last = self.last_stamp_ns
        if last is None:
            self.last_stamp_ns = stamp_ns
            return ClockVerdict("first", 0.0, None, stamp_ns)
        if stamp_ns <= last:
            what = "repeats" if stamp_ns == last else f"is {(last - stamp_ns) / NS_PER_S:.3f} s older than"
            return ClockVerdict("skip", 0.0, f"frame stamp {stamp_ns} {what} the last frame's ({last}): frame skipped")
        dt = (stamp_ns - last) / NS_PER_S
        self.last_stamp_ns = stamp_ns
        if dt > self.max_time_jump_s:
            return ClockVerdict(
                "reset",
                dt,
                f"frame stamp {stamp_ns} is {dt:.3f} s after the last frame's ({last}), "
                f"more than max_time_jump_s={self.max_time_jump_s:g}: {self.tracks} reset",
                stamp_ns,
            )
        return ClockVerdict("step", dt, None, stamp_ns)

    def forget(self) -> None:
        """Accept any next stamp as a first frame (after an external reset)."""
        self.last_stamp_ns = None
