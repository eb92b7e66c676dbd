"""``python -m services.grouper synthesize``: write synthetic F-formation scenes as a frames file.

    python -m services.grouper synthesize --frames 2000 --seed 0 --out synthetic.jsonl

The file has the shared datasets' JSON-lines format, with ground-truth groups, so it can be passed to
``evaluate --auxiliary`` or ``train --data`` like any annotated dataset (see
``services.grouper.synthetic_formations``).
"""

from __future__ import annotations

import argparse

from common.cli import UserError
from common.scene_io import write_frames
from services.grouper.synthetic_formations import FormationSampler


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--frames", type=int, default=2000, help="number of scenes to draw (default 2000)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (the same seed gives the same file)")
    parser.add_argument("--out", required=True, metavar="OUT.jsonl", help="where to write the frames")


def run(args: argparse.Namespace) -> int:
    if args.frames < 1:
        raise UserError(f"--frames must be at least 1, got {args.frames}")
    frames = FormationSampler().frames(args.frames, seed=args.seed)
    try:
        write_frames(args.out, frames)
    except OSError as exc:
        raise UserError(f"cannot write {args.out}: {exc.strerror or exc}") from None
    people = sum(len(f) for f in frames)
    grouped = sum(len(g) for f in frames for g in f.groups)
    print(f"wrote {len(frames)} synthetic frames to {args.out} ({people} people, {grouped} of them in groups)")
    return 0
