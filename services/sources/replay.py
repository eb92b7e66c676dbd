"""Dataset replay: frames of a ``../shared/datasets/<name>/frames.jsonl`` file as ``growl.people``.

Third-person mode: the positions are the dataset's own floor coordinates (``frame_id`` = dataset
name), the ids are the dataset's person ids, so the grouper's output can be scored against the
file's ground truth by frame (``seq`` = index of the frame in the file).

Simulated robots (``--robots N``): N robots ``<robot>0`` .. ``<robot>N-1`` replay the same file, each
from its own start (spread evenly over the file, so they show different scenes at one time) at the
full rate each, their frames interleaved evenly in time (robot i at phase i/N of the period), as N
cameras running independently would be: one source for a many-robot grouper or its benchmark.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from common.messages.people import People, PersonEntry
from common.messages.trace import Stage
from common.paths import datasets_dir
from common.scene import Frame


def dataset_path(name_or_path: str) -> Path:
    """A dataset name under :func:`common.paths.datasets_dir` (``$GROWL_DATASETS``, else ``../shared/datasets``),
    or a file path."""
    p = Path(name_or_path)
    if p.suffix == ".jsonl" or p.is_file():
        if not p.is_file():
            raise FileNotFoundError(f"dataset file not found: {p}")
        return p
    root = datasets_dir()
    path = root / name_or_path / "frames.jsonl"
    if not path.is_file():
        known = sorted(d.name for d in root.iterdir() if (d / "frames.jsonl").is_file()) if root.is_dir() else []
        raise FileNotFoundError(f"no dataset {name_or_path!r} at {path} (known: {', '.join(known) or 'none'})")
    return path


def people_from_frame(frame: Frame, robot: str, seq: int, frame_id: str, stamp_ns: int | None = None) -> People:
    """One dataset frame as a people payload (ground-truth groups are not sent)."""
    now = time.time_ns() if stamp_ns is None else stamp_ns
    return People(
        robot=robot,
        seq=seq,
        stamp_ns=now,
        frame_id=frame_id,
        source=f"replay:{frame_id}:{frame.frame}",
        people=tuple(PersonEntry(p.id, p.x, p.y, p.theta) for p in frame.people),
        trace=(Stage("replay", frame_id, "", f"{os.getpid()}", now, now),),
    )


def simulated_robot_ids(prefix: str, count: int) -> tuple[str, ...]:
    """``prefix0 .. prefix{count-1}``: the ids of ``--robots count``."""
    if count < 1:
        raise ValueError(f"--robots must be >= 1, got {count}")
    return tuple(f"{prefix}{i}" for i in range(count))


@dataclass(frozen=True)
class ReplaySend:
    """One frame to send: which robot, which frame of the file (its ``seq``)."""

    robot: str
    index: int


def interleaved_sends(robots: tuple[str, ...], n_frames: int, start: int = 0, loop: bool = False) -> Iterator[ReplaySend]:
    """The send order of ``robots`` replaying ``n_frames`` frames: one frame of each robot per round,
    robot ``i`` starting ``i * n_frames // len(robots)`` frames after ``start``. Ends after one pass
    of the file per robot unless ``loop``."""
    if n_frames < 1:
        raise ValueError(f"no frames to replay from index {start}")
    offsets = [i * n_frames // len(robots) for i in range(len(robots))]
    step = 0
    while loop or step < n_frames:
        for robot, offset in zip(robots, offsets, strict=True):
            yield ReplaySend(robot, start + (offset + step) % n_frames)
        step += 1
