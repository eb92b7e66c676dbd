"""``python -m services.grouper plot``: PNG figures drawn with OpenCV (no plotting library).

    python -m services.grouper plot frame --data FILE --frame ID [--method growl] [--set K=V ...] --out frame.png
    python -m services.grouper plot summary [--results benchmarks/results/grouping.json] --out f1.png

``frame``: one frame from the top, people as oriented arrows, ground-truth groups (left) beside the
predicted groups (right), pair probabilities as edge shading (methods that have them).
``summary``: F1 per method and setting at T=2/3 and T=1, read from the grouping section's JSON (what
docs/RESULTS.md's grouping table is rendered from).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from common.cli import UserError
from common.scene_io import read_frames
from services.grouper.cli.common_args import parse_settings
from services.grouper.methods import make_method, method_names
from services.grouper.plots.drawing import draw_frame_comparison, draw_summary, write_png
from services.grouper.plots.summary_table import DEFAULT_GROUPING_JSON, SummaryDataError, read_f1_table


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="figure", metavar="FIGURE", parser_class=type(parser))
    sub.required = True
    f = sub.add_parser("frame", help="one frame: ground truth beside prediction")
    f.add_argument("--data", required=True, help="frame file (JSON lines)")
    f.add_argument("--frame", default=None, help="frame id (default: the first frame)")
    f.add_argument("--method", default="growl", help=f"grouping method ({', '.join(method_names())})")
    f.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE", help="method parameter")
    f.add_argument("--orientation", choices=("head", "body"), default="head")
    f.add_argument("--out", required=True, help="PNG to write")
    s = sub.add_parser("summary", help="F1 per method per setting, from the grouping results (JSON)")
    s.add_argument(
        "--results",
        default=str(DEFAULT_GROUPING_JSON),
        help="the grouping section's JSON (default %(default)s, from the repository root)",
    )
    s.add_argument("--out", required=True, help="PNG to write")


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise UserError(f"--out must end in .png, got {out}")
    if args.figure == "frame":
        frames = read_frames(args.data, orientation=args.orientation)
        if not frames:
            raise UserError(f"{args.data}: no frames")
        if args.frame is None:
            frame = frames[0]
        else:
            match = [f for f in frames if f.frame == args.frame]
            if not match:
                raise UserError(f"{args.data}: no frame with id {args.frame!r}")
            frame = match[0]
        method = make_method(args.method, **parse_settings(args.settings))
        predicted = method.predict(frame)
        probs = method.pair_probabilities(frame)
        image = draw_frame_comparison(frame, predicted, probs, title=f"{args.method}  frame {frame.frame}")
    else:
        try:
            table = read_f1_table(args.results)
        except SummaryDataError as exc:
            raise UserError(f"--results {exc}") from exc
        if not table:
            raise UserError(f"--results {args.results}: the grouping results hold no rows")
        image = draw_summary(table)
    write_png(out, image)
    print(f"wrote {out} ({image.shape[1]}x{image.shape[0]})")
    return 0
