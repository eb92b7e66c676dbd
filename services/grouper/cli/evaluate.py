"""``python -m services.grouper evaluate``: score a grouping method under an evaluation protocol.

    python -m services.grouper evaluate --method gcff --data ../shared/datasets/cocktail_party/frames.jsonl \\
        --protocol folds5 [--train FILE ...] [--auxiliary FILE ... [--repeat K]] [--seeds N] \\
        [--orientation head|body] [--set KEY=VALUE ...] [--temporal] [--json]

Prints P, R and F1 (Setti's metric) at T = 2/3 and T = 1, mean ± std over seeds or folds; ``--json``
prints the full result (per-run scores, parameters and fitted attributes, the GROWL-compatible score) instead.
``--temporal`` also scores the causal temporal mode of each fitted model (services/grouper/temporal):
the data file is read as streams in file order, one per sequence, with the ids as given.
"""

from __future__ import annotations

import argparse
import json
import sys

from services.grouper.cli.common_args import add_method_arguments, parse_settings, read_many
from services.grouper.evaluation import evaluate, format_table
from services.grouper.methods import make_method
from services.grouper.protocols import PROTOCOLS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_method_arguments(parser)
    parser.add_argument("--data", required=True, help="annotated frames (JSON lines); the test frames for 'cross'")
    parser.add_argument("--train", nargs="+", default=[], metavar="FILE", help="training frames (protocol 'cross')")
    parser.add_argument(
        "--protocol",
        required=True,
        choices=PROTOCOLS,
        help="paper (random 60/40, temporally leaky), temporal (60/20/20 blocks), folds5, cross",
    )
    parser.add_argument(
        "--auxiliary",
        nargs="+",
        default=[],
        metavar="FILE",
        help="frames of other datasets added to every split's training part (never to validation or test)",
    )
    parser.add_argument(
        "--repeat", type=int, default=1, help="repeat each split's own training frames K times beside --auxiliary"
    )
    parser.add_argument("--seeds", type=int, default=None, help="paper: random splits (default 5); else training seeds")
    parser.add_argument(
        "--temporal",
        action="store_true",
        help="also score the temporal mode of the same models (filter factor chosen on validation streams)",
    )
    parser.add_argument("--json", action="store_true", help="print the full result as JSON")
    parser.add_argument("--quiet", action="store_true", help="no per-run progress on stderr")


def run(args: argparse.Namespace) -> int:
    params = parse_settings(args.settings)
    if args.seeds is not None and args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    make_method(args.method, **params)  # unknown method or parameter: say so before reading any file
    frames = read_many([args.data], args.orientation)
    train = read_many(args.train, args.orientation) if args.train else None
    auxiliary = read_many(args.auxiliary, args.orientation) if args.auxiliary else []
    if args.repeat < 1:
        raise ValueError(f"--repeat must be >= 1, got {args.repeat}")
    progress = None if args.quiet or args.json else (lambda msg: print(msg, file=sys.stderr, flush=True))
    result = evaluate(
        args.method, frames, args.protocol, params, train, args.seeds, progress, auxiliary, args.repeat, args.temporal
    )
    result["data"] = args.data
    result["train"] = list(args.train)
    result["auxiliary"] = list(args.auxiliary)
    result["orientation"] = args.orientation
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print(format_table(result))
    return 0
