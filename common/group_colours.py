"""One colour per group track, the same in every picture of the product (PNG viewer, live page, RViz).

``group_colour(id)`` picks from ``PALETTE`` by the CRC-32 of the group's id, so a group keeps its
colour from frame to frame and across processes; people in no group are ``GREY``. RGB, 0-255.
"""

from __future__ import annotations

import zlib

PALETTE = [
    (230, 25, 75),
    (60, 180, 75),
    (0, 130, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 240, 240),
    (240, 50, 230),
    (210, 245, 60),
    (250, 190, 212),
    (0, 128, 128),
]  # RGB
GREY = (150, 150, 150)


def group_colour(group_id: str) -> tuple[int, int, int]:
    """A group track's colour, the same in every frame (CRC-32 of its id: stable across processes)."""
    return PALETTE[zlib.crc32(group_id.encode()) % len(PALETTE)]
