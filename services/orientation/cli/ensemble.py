"""``python -m services.orientation ensemble``: join trained biternion models (``train --out`` folders)
into one ``BiternionEnsemble`` (mean of their unit biternions), score it on synthetic validation
crops, and write weights, ONNX export and manifest to ``--out`` like ``train`` does.

The validation crops are the first member's (its ``--cache`` file, or rendered again from its
manifest's seed, count, style and crop mode), so that member and the ensemble are judged on the
same data; flip test-time augmentation is chosen on them too. Real crops (``--nicr``) are only
reported."""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np
import torch

from common.cli import UserError
from services.orientation.cli.train import NICR_DEFAULT
from services.orientation.metrics import orientation_scores
from services.orientation.orientation_model import (
    MANIFEST_NAME,
    OrientationModel,
    build_network,
    model_files_manifest,
    save_half_weights,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--members", nargs="+", required=True, help="model folders written by 'train --out' (2 or more)")
    p.add_argument("--out", required=True, help="output folder for the ensemble's weights + manifest")
    p.add_argument("--val-cache", default=None, help="the first member's training cache (.npz with val_x, val_y) to reuse")
    p.add_argument("--plain-val", type=int, default=3000, help="plain-style synthetic crops also reported (0 = none)")
    p.add_argument("--workers", type=int, default=2, help="processes rendering crops")
    p.add_argument("--threads", type=int, default=2, help="torch threads")
    p.add_argument("--nicr", default=str(NICR_DEFAULT), help="NICR-layout crop folder to report on (not used for selection)")


def _load_member(folder: str) -> tuple[OrientationModel, dict]:
    path = Path(folder)
    if not (path / MANIFEST_NAME).is_file():
        raise UserError(f"--members: {path} has no {MANIFEST_NAME} (a 'train --out' folder is expected)")
    est = OrientationModel.load(str(path))
    if int(est.manifest.get("recipe", {}).get("members", 1)) != 1:
        raise UserError(f"--members: {path} is an ensemble already; give its single members")
    return est, est.manifest


def _validation(args, first: dict) -> tuple[np.ndarray, np.ndarray]:
    data = first.get("data", {})
    if args.val_cache:
        if not Path(args.val_cache).is_file():
            raise UserError(f"--val-cache: {args.val_cache} not found")
        d = np.load(args.val_cache)
        if len(d["val_x"]) != int(data.get("val", -1)) or int(d["seed"]) != int(data.get("train_seed", -1)):
            raise UserError(f"--val-cache: {args.val_cache} is not the first member's data (count or seed differ)")
        return d["val_x"], d["val_y"]
    from services.orientation.dataset import make_synthetic_crops

    return make_synthetic_crops(
        int(data["val"]),
        int(data["val_seed"]),
        workers=args.workers,
        mode=str(data.get("crop_mode", "stretch")),
        style=str(data.get("style", "plain")),
    )


def run(args: argparse.Namespace) -> int:
    if len(args.members) < 2:
        raise UserError("--members: give at least two model folders")
    torch.set_num_threads(max(1, args.threads))
    members = [_load_member(m) for m in args.members]
    keys = {
        (m.crop_mode, m.manifest.get("recipe", {}).get("width", 16), m.manifest.get("recipe", {}).get("hidden", 128))
        for m, _ in members
    }
    if len(keys) != 1:
        raise UserError(f"--members: crop mode, width and hidden size must agree, got {sorted(map(str, keys))}")
    crop_mode, width, hidden = keys.pop()
    first = members[0][1]
    vx, vy = _validation(args, first)

    recipe = {"members": len(members), "width": int(width), "hidden": int(hidden)}
    model = build_network(recipe)
    state = {f"members.{i}.{k}": v for i, (m, _) in enumerate(members) for k, v in m.model.state_dict().items()}
    model.load_state_dict(state)
    out = Path(args.out)
    weights = save_half_weights(model, out)
    est = OrientationModel.load(str(weights), manifest={"recipe": recipe, "data": {"crop_mode": crop_mode}})

    scores: dict[str, dict] = {}
    for name, e in [("ensemble", est)] + [(f"member_{i}", m) for i, (m, _) in enumerate(members)]:
        scores[name] = {
            "synthetic_val": orientation_scores(e.predict_crops(vx, flip_tta=False), vy),
            "synthetic_val_flip_tta": orientation_scores(e.predict_crops(vx, flip_tta=True), vy),
        }
    use_tta = scores["ensemble"]["synthetic_val_flip_tta"]["mae_deg"] < scores["ensemble"]["synthetic_val"]["mae_deg"]
    final = dict(scores.pop("ensemble"))
    if args.plain_val > 0 and str(first["data"].get("style", "plain")) != "plain":
        from services.orientation.dataset import make_synthetic_crops

        cached = Path(args.val_cache).with_suffix(".plainval.npz") if args.val_cache else None  # written by 'train --cache'
        if (
            cached is not None
            and cached.is_file()
            and len(np.load(cached)["x"]) == args.plain_val
            and int(np.load(cached)["seed"]) == int(first["data"]["val_seed"])
            and str(np.load(cached)["crop_mode"]) == crop_mode
        ):
            px, py = np.load(cached)["x"], np.load(cached)["y"]
        else:
            px, py = make_synthetic_crops(
                args.plain_val, int(first["data"]["val_seed"]), workers=args.workers, mode=crop_mode, style="plain"
            )
        final["synthetic_val_plain"] = orientation_scores(est.predict_crops(px, flip_tta=False), py)
        final["synthetic_val_plain_flip_tta"] = orientation_scores(est.predict_crops(px, flip_tta=True), py)
    nicr = Path(args.nicr)
    if nicr.is_dir():
        from services.orientation.dataset import load_crop_folder

        nx, ny, _ = load_crop_folder(nicr, mode=crop_mode)
        final["nicr_real"] = orientation_scores(est.predict_crops(nx, flip_tta=use_tta), ny)
        final["nicr_real_other_tta"] = orientation_scores(est.predict_crops(nx, flip_tta=not use_tta), ny)
    manifest = {
        **model_files_manifest(est.model, out, "ensemble"),
        "data": {**first.get("data", {}), "note": "validation = the first member's validation crops"},
        "recipe": {
            **recipe,
            "combination": "renormalised mean of the members' unit biternions",
            "best_epoch": first.get("recipe", {}).get("best_epoch"),
            "train_seconds": round(sum(float(m.get("recipe", {}).get("train_seconds", 0)) for _, m in members), 1),
        },
        "members": [
            {
                "made_by": m.get("made_by"),
                "sha256": m.get("sha256"),
                "recipe": m.get("recipe"),
                "data": m.get("data"),
                "scores_on_first_members_val": scores[f"member_{i}"],
                "own_scores": m.get("scores"),
            }
            for i, (_, m) in enumerate(members)
        ],
        "inference": {
            "flip_tta": bool(use_tta),
            "convention": "ray-relative, 0 = facing the camera, +90 deg = facing image-right",
        },
        "scores": final,
        "environment": {"torch": torch.__version__, "python": platform.python_version()},
    }
    (out / MANIFEST_NAME).write_text(json.dumps(manifest, indent=2) + "\n")
    print(
        json.dumps({"weights": str(weights), "sha256": manifest["sha256"], "scores": final, "members_on_val": scores}, indent=2)
    )
    return 0
