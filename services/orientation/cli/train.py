"""``python -m services.orientation train``: render synthetic crops, train the biternion network,
write the weights and a manifest (data, recipe, scores, sha256) to ``--out``.

``--out`` is required: the bundled model lives in the installed package (``models/orientation``), which
a training run must not overwrite unasked; to replace it, pass that folder explicitly."""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch

from common.cli import UserError
from common.paths import fixtures_dir
from services.orientation.metrics import orientation_scores
from services.orientation.orientation_model import MANIFEST_NAME, model_files_manifest, save_half_weights
from services.orientation.training import Recipe, progress_bar, train_network

NICR_DEFAULT = fixtures_dir() / "nicr_orientation_examples"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--train", type=int, default=30000, help="synthetic training crops (default 30000)")
    p.add_argument("--val", type=int, default=3000, help="synthetic validation crops (default 3000)")
    p.add_argument("--epochs", type=int, default=16)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--lr", type=float, default=3e-3)
    p.add_argument("--seed", type=int, default=0, help="data and training seed (validation uses seed + 1)")
    p.add_argument("--workers", type=int, default=2, help="processes rendering crops")
    p.add_argument("--threads", type=int, default=2, help="torch threads (at most 2 on shared machines)")
    p.add_argument(
        "--out", required=True, help="output folder for weights + manifest (models/orientation replaces the bundled model)"
    )
    p.add_argument("--cache", default=None, help="optional .npz to reuse/save the rendered crops")
    p.add_argument("--nicr", default=str(NICR_DEFAULT), help="NICR-layout crop folder to report on (not used for selection)")
    p.add_argument(
        "--crop-mode",
        choices=["stretch", "aspect"],
        default="aspect",
        help="resample boxes as they are (stretch) or grown to the crop's aspect ratio first (aspect, default)",
    )
    p.add_argument(
        "--style",
        choices=["plain", "randomised"],
        default="plain",
        help="synthetic crops as in the demo scenes (plain) or domain-randomised clothing, boxes and sensor (randomised)",
    )
    p.add_argument("--ema", type=float, default=0.0, help="decay of an exponential moving average of the weights (0 = off)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _data(args) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    from services.orientation.dataset import make_synthetic_crops

    if args.cache and Path(args.cache).is_file():
        d = np.load(args.cache)
        same = len(d["train_x"]) == args.train and len(d["val_x"]) == args.val and int(d["seed"]) == args.seed
        same = same and str(d.get("style", "plain")) == args.style
        if same and str(d.get("crop_mode", "stretch")) == args.crop_mode:
            return d["train_x"], d["train_y"], d["val_x"], d["val_y"], float(d["seconds"])
        print(f"cache {args.cache} does not match --train/--val/--seed/--style/--crop-mode; re-rendering", file=sys.stderr)
    t0 = time.perf_counter()
    show = None if args.quiet else (lambda i, n: progress_bar("rendering train crops", i, n))
    tx, ty = make_synthetic_crops(
        args.train, args.seed, workers=args.workers, progress=show, mode=args.crop_mode, style=args.style
    )
    show = None if args.quiet else (lambda i, n: progress_bar("rendering val crops", i, n))
    vx, vy = make_synthetic_crops(
        args.val, args.seed + 1, workers=args.workers, progress=show, mode=args.crop_mode, style=args.style
    )
    seconds = time.perf_counter() - t0
    if args.cache:
        np.savez(
            args.cache,
            train_x=tx,
            train_y=ty,
            val_x=vx,
            val_y=vy,
            seed=args.seed,
            seconds=seconds,
            crop_mode=args.crop_mode,
            style=args.style,
        )
    return tx, ty, vx, vy, seconds


def _plain_val(args) -> tuple[np.ndarray, np.ndarray]:
    """The plain-style validation crops (seed + 1) that a randomised run also reports on."""
    from services.orientation.dataset import make_synthetic_crops

    path = Path(args.cache).with_suffix(".plainval.npz") if args.cache else None
    if path is not None and path.is_file():
        d = np.load(path)
        if len(d["x"]) == args.val and int(d["seed"]) == args.seed + 1 and str(d["crop_mode"]) == args.crop_mode:
            return d["x"], d["y"]
    x, y = make_synthetic_crops(args.val, args.seed + 1, workers=args.workers, mode=args.crop_mode, style="plain")
    if path is not None:
        np.savez(path, x=x, y=y, seed=args.seed + 1, crop_mode=args.crop_mode)
    return x, y


def run(args: argparse.Namespace) -> int:
    if args.train < 1 or args.val < 1 or args.epochs < 1:
        raise UserError("--train, --val and --epochs must be >= 1")
    torch.set_num_threads(max(1, args.threads))
    tx, ty, vx, vy, data_s = _data(args)
    print(f"data: {len(tx)} train + {len(vx)} val crops in {data_s:.0f} s", file=sys.stderr)
    if not 0.0 <= args.ema < 1.0:
        raise UserError(f"--ema must be in [0, 1), got {args.ema}")
    recipe = Recipe(epochs=args.epochs, batch=args.batch, lr=args.lr, seed=args.seed, ema=args.ema)
    result = train_network(tx, ty, vx, vy, recipe, log=lambda m: print(m, file=sys.stderr), show_progress=not args.quiet)

    out = Path(args.out)
    weights = save_half_weights(result.model, out)

    from services.orientation.orientation_model import OrientationModel

    est = OrientationModel.load(
        str(weights), manifest={"recipe": {"width": recipe.width, "hidden": recipe.hidden}, "data": {"crop_mode": args.crop_mode}}
    )
    scores = {
        "synthetic_val": orientation_scores(est.predict_crops(vx, flip_tta=False), vy),
        "synthetic_val_flip_tta": orientation_scores(est.predict_crops(vx, flip_tta=True), vy),
    }
    if args.style != "plain":
        px, py = _plain_val(args)
        scores["synthetic_val_plain"] = orientation_scores(est.predict_crops(px, flip_tta=False), py)
        scores["synthetic_val_plain_flip_tta"] = orientation_scores(est.predict_crops(px, flip_tta=True), py)
    # test-time flipping is chosen on synthetic validation only
    use_tta = scores["synthetic_val_flip_tta"]["mae_deg"] < scores["synthetic_val"]["mae_deg"]
    nicr = Path(args.nicr)
    if nicr.is_dir():
        from services.orientation.dataset import load_crop_folder

        nx, ny, _ = load_crop_folder(nicr, mode=args.crop_mode)
        scores["nicr_real"] = orientation_scores(est.predict_crops(nx, flip_tta=use_tta), ny)
    manifest = {
        **model_files_manifest(est.model, out, "train"),
        "data": {
            "generator": "services.orientation.dataset.make_synthetic_crops",
            "train": len(tx),
            "val": len(vx),
            "train_seed": args.seed,
            "val_seed": args.seed + 1,
            "crop_size": list(tx.shape[1:]),
            "crop_mode": args.crop_mode,
            "style": args.style,
            "render_seconds": round(data_s, 1),
        },
        "recipe": {
            **recipe.__dict__,
            "loss": "von Mises on biternions",
            "optimiser": "AdamW + OneCycle",
            "augmentation": "horizontal flip (phi -> -phi)",
            "selection": "best synthetic-val MAE epoch" + (" (EMA weights)" if recipe.ema > 0 else ""),
            "best_epoch": result.best_epoch,
            "train_seconds": round(result.seconds, 1),
            "threads": args.threads,
        },
        "inference": {
            "flip_tta": bool(use_tta),
            "convention": "ray-relative, 0 = facing the camera, +90 deg = facing image-right",
        },
        "scores": scores,
        "history": result.history,
        "environment": {"torch": torch.__version__, "python": platform.python_version()},
    }
    (out / MANIFEST_NAME).write_text(json.dumps(manifest, indent=2) + "\n")
    print(json.dumps({"weights": str(weights), "sha256": manifest["sha256"], "scores": scores}, indent=2))
    return 0
