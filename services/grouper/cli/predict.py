"""``python -m services.grouper predict``: write a scene file with the predicted groups.

    python -m services.grouper predict --method gcff [--model PATH] [--train FILE ...] [--set KEY=VALUE ...] \\
        --data IN.jsonl --out OUT.jsonl [--temporal [--memory M] [--filter switching|exponential]]

The output has the input's frames and people unchanged (head and body orientation both kept) and
``groups`` replaced by the prediction. With ``--train`` the method is fitted first (hyperparameters
chosen on the last contiguous 20 % of the training frames); ``--model`` loads a trained model
(GROWL). ``--temporal`` groups causally with the past (services/grouper/temporal): the data file is
read as streams in file order, one per sequence (``temporal.streams``), with the ids as given, and
pair scores are filtered with ``--memory`` per frame (with ``--train``, chosen on the training
file's last 20 % as validation streams when ``--memory`` is not given). ``--filter`` picks the
filter (default: switching for link probabilities, exponential for co-membership).
"""

from __future__ import annotations

import argparse

from common.cli import UserError
from common.scene_io import read_frames, write_frames
from services.grouper.cli.common_args import add_method_arguments, parse_settings, read_many
from services.grouper.methods import make_method, method_class
from services.grouper.protocols import temporal_holdout
from services.grouper.temporal.pair_filter import check_memory
from services.grouper.temporal.selection import choose_memory
from services.grouper.temporal.stream import EXPONENTIAL, SWITCHING, TemporalGrouping
from services.grouper.temporal.streams import split_streams


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_method_arguments(parser)
    parser.add_argument("--model", default=None, metavar="PATH", help="trained model to load (methods with a 'model' parameter)")
    parser.add_argument("--train", nargs="+", default=[], metavar="FILE", help="annotated frames to fit the method on first")
    parser.add_argument("--data", required=True, metavar="IN.jsonl", help="frames to group")
    parser.add_argument("--out", required=True, metavar="OUT.jsonl", help="where to write the frames with predicted groups")
    parser.add_argument("--temporal", action="store_true", help="group each stream causally, using its earlier frames")
    parser.add_argument(
        "--memory",
        type=float,
        default=None,
        help="--temporal: filter factor per frame in [0, 1) (default: chosen on --train's validation part, else 0.5)",
    )
    parser.add_argument(
        "--filter",
        choices=(SWITCHING, EXPONENTIAL),
        default=None,
        help="--temporal: the pair filter (default: switching for link probabilities, exponential for co-membership)",
    )


def run(args: argparse.Namespace) -> int:
    params = parse_settings(args.settings)
    if args.model is not None:
        if "model" not in method_class(args.method).param_defaults():
            raise UserError(f"method '{args.method}' takes no --model")
        params["model"] = args.model
    estimator = make_method(args.method, **params)
    if args.filter is not None and not args.temporal:
        raise UserError("--filter is used only with --temporal")
    if args.memory is not None:
        if not args.temporal:
            raise UserError("--memory is used only with --temporal")
        try:
            check_memory(args.memory, "--memory")
        except ValueError as exc:
            raise UserError(str(exc)) from None
    frames = read_frames(args.data)  # as stored; the method may see body orientation instead
    memory = 0.5 if args.memory is None else args.memory
    if args.train:
        train = read_many(args.train, args.orientation)
        if args.temporal and args.memory is None:
            fit, validation = temporal_holdout(train)
            estimator.fit(fit, validation)
            memory, _ = choose_memory(estimator, split_streams(validation), filter_kind=args.filter)
        else:
            estimator.fit(train)
    try:
        seen = [frame.with_orientation(args.orientation) for frame in frames]
    except ValueError as exc:
        raise UserError(f"{args.data}: {exc}") from None
    if args.temporal:
        try:
            grouping = TemporalGrouping(estimator, memory, filter_kind=args.filter)
        except ValueError as exc:
            raise UserError(f"--filter: {exc}") from None
        predicted = {id(f): g for stream in split_streams(seen) for f, g in zip(stream, grouping.run(stream))}
        out = [frame.with_groups(predicted[id(s)]) for frame, s in zip(frames, seen)]
    else:
        out = [frame.with_groups(estimator.predict(s)) for frame, s in zip(frames, seen)]
    try:
        write_frames(args.out, out)
    except OSError as exc:
        raise UserError(f"cannot write {args.out}: {exc.strerror or exc}") from None
    mode = f", temporal, {grouping.filter_kind} filter, memory {memory:g}" if args.temporal else ""
    print(f"wrote {len(out)} frames to {args.out} ({getattr(estimator, 'model_id', args.method)}{mode})")
    return 0
