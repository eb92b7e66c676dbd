"""A small bounded buffer of recent depth frames, so detections can be joined with the depth frame
they were computed from (by sequence number), even though the two arrive on different keys."""

from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np

from common.messages.camera_frame import CameraFrame


@dataclass(frozen=True)
class BufferedDepth:
    frame: CameraFrame
    received_ns: int


class DepthBuffer:
    def __init__(self, capacity: int = 8) -> None:
        if capacity < 1:
            raise ValueError(f"depth buffer capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self._frames: collections.OrderedDict[int, BufferedDepth] = collections.OrderedDict()

    def add(self, frame: CameraFrame, received_ns: int) -> None:
        self._frames[frame.seq] = BufferedDepth(frame, received_ns)
        self._frames.move_to_end(frame.seq)
        while len(self._frames) > self.capacity:
            self._frames.popitem(last=False)

    def get(self, seq: int) -> BufferedDepth | None:
        return self._frames.get(seq)

    def span(self) -> tuple[int, int] | None:
        """(lowest, highest) sequence number held, or None when empty."""
        if not self._frames:
            return None
        seqs = list(self._frames)
        return min(seqs), max(seqs)

    def depth(self, seq: int) -> np.ndarray | None:
        item = self.get(seq)
        return None if item is None else item.frame.depth_mm

    def __len__(self) -> int:
        return len(self._frames)
