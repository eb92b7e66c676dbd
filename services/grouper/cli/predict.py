"""``python -m services.grouper predict``: write a scene file with the predicted groups.

    python -m services.grouper predict --method gcff [--model PATH] [--train FILE ...] [--set KEY=VALUE ...] \\
        --data IN.jsonl --out OUT.jsonl

The output has the input's frames and people unchanged (head and body orientation both kept) and
``groups`` replaced by the prediction. With ``--train`` the method is fitted first (hyperparameters
chosen on the last contiguous 20 % of the training frames); ``--model`` loads a trained model
(GROWL).
"""

from __future__ import annotations

import argparse

from common.cli import UserError
from common.scene_io import read_frames, write_frames
from services.grouper.cli.common_args import add_method_arguments, parse_settings, read_many
from services.grouper.methods import make_method, method_class


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_method_arguments(parser)
    parser.add_argument("--model", default=None, metavar="PATH", help="trained model to load (methods with a 'model' parameter)")
    parser.add_argument("--train", nargs="+", default=[], metavar="FILE", help="annotated frames to fit the method on first")
    parser.add_argument("--data", required=True, metavar="IN.jsonl", help="frames to group")
    parser.add_argument("--out", required=True, metavar="OUT.jsonl", help="where to write the frames with predicted groups")


def run(args: argparse.Namespace) -> int:
    params = parse_settings(args.settings)
    if args.model is not None:
        if "model" not in method_class(args.method).param_defaults():
            raise UserError(f"method '{args.method}' takes no --model")
        params["model"] = args.model
    estimator = make_method(args.method, **params)
    frames = read_frames(args.data)  # as stored; the method may see body orientation instead
    if args.train:
        estimator.fit(read_many(args.train, args.orientation))
    out = []
    for frame in frames:
        try:
            seen = frame.with_orientation(args.orientation)
        except ValueError as exc:
            raise UserError(f"{args.data}: {exc}") from None
        out.append(frame.with_groups(estimator.predict(seen)))
    try:
        write_frames(args.out, out)
    except OSError as exc:
        raise UserError(f"cannot write {args.out}: {exc.strerror or exc}") from None
    print(f"wrote {len(out)} frames to {args.out} ({getattr(estimator, 'model_id', args.method)})")
    return 0
