"""``python -m services.detector evaluate``: recall and precision at IoU 0.4 on synthetic scenes,
and the median detector time per frame."""

from __future__ import annotations

import argparse
import json

from common.cli import UserError
from services.detector.backends import backend_names, make_backend
from services.detector.evaluation import evaluate_backend, evaluation_scenes


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", default="depth", choices=backend_names())
    p.add_argument("--scenes", type=int, default=50, help="number of synthetic scenes (seeds SEED..SEED+N-1)")
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--iou", type=float, default=0.4)
    p.add_argument("--model", default=None, help="ONNX model file (onnx backend)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    if args.scenes < 1:
        raise UserError("--scenes must be >= 1")
    if not 0 < args.iou < 1:
        raise UserError("--iou must be in (0, 1)")
    options = {"model": args.model} if args.backend == "onnx" else {}
    if args.backend == "onnx" and not args.model:
        raise UserError("the onnx backend needs --model PATH")
    backend = make_backend(args.backend, **options)
    score = evaluate_backend(backend, evaluation_scenes(args.scenes, args.seed), iou=args.iou)
    result = {
        "backend": args.backend,
        "scenes": args.scenes,
        "seed": args.seed,
        "iou": args.iou,
        **score.as_dict(),
        "describe": backend.describe(),
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{args.backend}: recall {score.recall:.3f} precision {score.precision:.3f} "
            f"({score.true_positives} TP, {score.false_positives} FP, {score.false_negatives} FN over {score.frames} scenes) "
            f"{score.ms_per_frame:.1f} ms/frame (median)"
        )
    return 0
