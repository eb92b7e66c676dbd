"""``python -m services.orientation evaluate``: orientation errors on a crop folder (NICR layout)
or on fresh synthetic crops; prints {"mae_deg", "median_deg", "flips", "n"} (flips = errors > 90 deg)."""

from __future__ import annotations

import argparse
import json
import time

from common.cli import UserError
from services.orientation.metrics import orientation_scores


def add_arguments(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--crops", help="folder laid out like shared/fixtures/nicr_orientation_examples")
    src.add_argument("--synthetic", type=int, help="number of fresh synthetic crops")
    p.add_argument("--seed", type=int, default=12345, help="seed of the synthetic crops (training uses 0 and 1)")
    p.add_argument("--model", default=None, help="model folder or weights file (default: bundled)")
    p.add_argument("--use-mask", action="store_true", help="apply the folder's person masks (default: the net's own depth mask)")
    p.add_argument(
        "--flip-tta", choices=["auto", "on", "off"], default="auto", help="test-time flip (auto = as the manifest says)"
    )
    p.add_argument("--json", action="store_true")


def run(args: argparse.Namespace) -> int:
    from services.orientation.orientation_model import OrientationModel

    est = OrientationModel.load(args.model)
    if args.crops:
        from services.orientation.dataset import load_crop_folder

        crops, labels, _ = load_crop_folder(args.crops, use_mask=args.use_mask, mode=est.crop_mode)
    else:
        if args.synthetic < 1:
            raise UserError("--synthetic must be >= 1")
        from services.orientation.dataset import make_synthetic_crops

        crops, labels = make_synthetic_crops(args.synthetic, args.seed, mode=est.crop_mode)
    tta = None if args.flip_tta == "auto" else args.flip_tta == "on"
    t0 = time.perf_counter()
    pred = est.predict_crops(crops, flip_tta=tta)
    ms = (time.perf_counter() - t0) * 1000.0 / max(1, len(crops))
    result = orientation_scores(pred, labels)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"MAE {result['mae_deg']} deg, median {result['median_deg']} deg, {result['flips']} flips > 90 deg, "
            f"n = {result['n']} ({ms:.2f} ms/crop batched, model {est.model_id})"
        )
    return 0
