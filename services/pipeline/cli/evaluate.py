"""``python -m services.pipeline evaluate``: synthetic scenes -> detector -> orientation ->
placement -> grouping method (the offline chain, ``services.pipeline.chain``), scored with Setti F1
against the scenes' true groups, per detector backend, with "detected people only" and "all
people" scoring (see ``services.pipeline.scoring``)."""

from __future__ import annotations

import argparse
import json
import sys

from common.cli import UserError
from services.detector.backends import backend_names, make_backend


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenes", type=int, default=50, help="test scenes (seeds SEED..SEED+N-1)")
    p.add_argument("--seed", type=int, default=20000)
    p.add_argument("--val-scenes", type=int, default=20, help="validation scenes for fitting the method (seeds VAL_SEED..)")
    p.add_argument("--val-seed", type=int, default=30000)
    p.add_argument("--backends", default="truth,depth", help=f"comma-separated detector backends ({', '.join(backend_names())})")
    p.add_argument("--onnx-model", default=None, help="model file for the onnx backend")
    p.add_argument("--method", default="gcff", help="grouping method (services.grouper.methods), e.g. gcff, proximity, growl")
    p.add_argument("--mode", choices=["metric", "normalised"], default="metric", help="placement mode")
    p.add_argument("--model", default=None, help="orientation model (default: bundled)")
    p.add_argument(
        "--fit",
        choices=["auto", "yes", "no"],
        default="auto",
        help="fit the method on the validation scenes "
        "(auto: yes, except pretrained growl models, which load their bundled weights)",
    )
    p.add_argument("--json", action="store_true")


PRETRAINED = ("growl", "growl-paper")


def should_fit(method: str, policy: str) -> bool:
    """Whether ``method`` is fitted on the validation scenes under ``--fit policy``."""
    return policy == "yes" or (policy == "auto" and method not in PRETRAINED)


def run(args: argparse.Namespace) -> int:
    from services.grouper.methods import make_method
    from services.grouper.step_payload import GrouperStep
    from services.orientation.orientation_model import OrientationModel
    from services.pipeline.scoring import perceive_scenes, score_pipeline

    if args.scenes < 1 or args.val_scenes < 0:
        raise UserError("--scenes must be >= 1 and --val-scenes >= 0")
    test_seeds = range(args.seed, args.seed + args.scenes)
    val_seeds = range(args.val_seed, args.val_seed + args.val_scenes)
    if set(test_seeds) & set(val_seeds):
        raise UserError("validation and test seeds overlap; move --val-seed")
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    if not backends:
        raise UserError("--backends is empty")
    orientation_model = OrientationModel.load(args.model)
    results = {
        "method": args.method,
        "mode": args.mode,
        "scenes": args.scenes,
        "seed": args.seed,
        "val_scenes": args.val_scenes,
        "val_seed": args.val_seed,
        "orientation_model": orientation_model.model_id,
        "backends": {},
    }
    for name in backends:
        options = {"model": args.onnx_model} if name == "onnx" else {}
        backend = make_backend(name, **options)
        method = make_method(args.method)
        if should_fit(args.method, args.fit) and args.val_scenes:
            val = [f.perceived for f in perceive_scenes(val_seeds, backend, orientation_model, args.mode)]
            method.fit(val, validation=val)
        frames = perceive_scenes(test_seeds, backend, orientation_model, args.mode)
        results["backends"][name] = score_pipeline(frames, GrouperStep(args.method, method))
        if not args.json:
            r = results["backends"][name]
            p = r["perception"]
            print(
                f"{name:>6}: F1 detected-only {r['detected_T2/3']['f1']:.3f} (T=1 {r['detected_T1']['f1']:.3f}), "
                f"all people {r['all_T2/3']['f1']:.3f} (T=1 {r['all_T1']['f1']:.3f}); "
                f"people found {p['detected']}/{p['people']}, FP {p['false_positives']}, "
                f"orientation MAE {p['orientation_mae_deg']} deg, position median {p['position_median_m']} m",
                file=sys.stdout,
            )
    if args.json:
        print(json.dumps(results))
    return 0
