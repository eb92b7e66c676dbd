"""``python -m services.grouper train``: train a GROWL model and write it with a manifest.

    python -m services.grouper train --config best --data salsa_ps salsa_cpp cocktail_party coffeebreak \\
        --out models/growl/default.pt [--seed 0] [--epochs N] [--orientation head|body]
        [--search [--search-widths 2 5 10 15 20] [--search-epochs 10 15 ... 250] [--search-folds 3]]

``--data`` takes frame files (JSON lines) or names of datasets under ``../shared/datasets``. Each file is
split in time: its first 80 % of frames train, its last 20 % are validation, the only frames used to
choose the checkpoint and the link threshold. ``--search`` first picks the embedding width and epochs
over the paper's grid by contiguous cross-validation on the training part alone (``growl.search``).
The manifest (``OUT`` with ``.json``) records the data, protocol, configuration, hyperparameters,
validation scores per file, git commit and sha256; its paths are relative
(``common.paths.portable_path``), so it names no folder of the machine that trained.
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import torch

from common.cli import UserError
from common.group_metric import TWO_THIRDS, score_frames
from common.paths import code_root, dataset_file, datasets_dir, portable_command, portable_path
from common.scene_io import read_frames
from services.grouper.growl import checkpoint
from services.grouper.growl.config import CONFIGS, get_config
from services.grouper.growl.inference import predict_groups
from services.grouper.growl.search import PAPER_EPOCHS, PAPER_WIDTHS, grid_search
from services.grouper.growl.training import train
from services.grouper.protocols import temporal_holdout


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default="best", choices=sorted(CONFIGS), help="GROWL configuration")
    parser.add_argument("--data", nargs="+", required=True, help="frame files or dataset names (../shared/datasets/NAME)")
    parser.add_argument("--out", required=True, help="model file to write (.pt); the manifest goes beside it (.json)")
    parser.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    parser.add_argument("--epochs", type=int, default=None, help="override the configuration's epochs")
    parser.add_argument("--orientation", choices=("head", "body"), default="head", help="facing direction used")
    parser.add_argument("--validation-fraction", type=float, default=0.2, help="last fraction of each file (default 0.2)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--search", action="store_true", help="choose width and epochs by cross-validation first")
    parser.add_argument("--search-widths", type=int, nargs="+", default=list(PAPER_WIDTHS), metavar="H")
    parser.add_argument("--search-epochs", type=int, nargs="+", default=list(PAPER_EPOCHS), metavar="E")
    parser.add_argument("--search-folds", type=int, default=3, metavar="K")


def resolve_data(arg: str) -> Path:
    """A frame file path, or a dataset name under ../shared/datasets."""
    path = Path(arg)
    if path.is_file():
        return path
    named = dataset_file(arg)
    if named.is_file():
        return named
    raise UserError(f"--data {arg!r}: neither a file nor a dataset in {datasets_dir()}")


def git_commit() -> str:
    """The commit of the checkout the code runs from; ``unknown`` for an installed copy (no git there)."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=code_root(), capture_output=True, text=True, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run(args: argparse.Namespace) -> int:
    if args.epochs is not None and args.epochs < 1:
        raise UserError(f"--epochs must be >= 1, got {args.epochs}")
    if not 0.0 < args.validation_fraction < 1.0:
        raise UserError(f"--validation-fraction must be in (0, 1), got {args.validation_fraction}")
    config = get_config(args.config)
    out = Path(args.out)
    if out.suffix != ".pt":
        raise UserError(f"--out must end in .pt, got {out}")
    torch.set_num_threads(max(1, args.threads))
    files = [resolve_data(a) for a in args.data]
    parts = []
    train_frames, val_frames = [], []
    for arg, path in zip(args.data, files):
        frames = read_frames(path, orientation=args.orientation)
        fit, val = temporal_holdout(frames, args.validation_fraction)
        parts.append((arg, path, fit, val))
        train_frames += fit
        val_frames += val
        print(f"{arg}: {len(fit)} training + {len(val)} validation frames", file=sys.stderr)
    search_record = None
    epochs = args.epochs
    if args.search:
        if args.epochs is not None:
            raise UserError("--search chooses the epochs itself: drop --epochs")
        found = grid_search(
            config,
            train_frames,
            args.search_widths,
            args.search_epochs,
            args.search_folds,
            args.seed,
            log=None if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True)),
        )
        config, epochs = found.config(config), found.epochs
        search_record = {
            "widths": args.search_widths,
            "epochs": args.search_epochs,
            "folds": args.search_folds,
            "chosen": {"hidden": found.hidden, "epochs": found.epochs, "cv_score": round(found.score, 4)},
            "table": [{"hidden": h, "epochs": e, "cv_score": round(v, 4)} for (h, e), v in sorted(found.table.items())],
            "criterion": "mean over contiguous folds of the training part of (F1@2/3 + F1@1) / 2",
        }
        print(f"search: hidden {found.hidden}, epochs {found.epochs} (cv {found.score:.3f})", file=sys.stderr)
    result = train(config, train_frames, val_frames, seed=args.seed, progress=not args.quiet, epochs=epochs)
    per_file = {}
    for arg, _path, _, val in parts:
        pred = predict_groups(result.net, config, result.threshold, val)
        truths = [f.groups for f in val]
        per_file[arg] = {
            "f1_t23": round(score_frames(truths, pred, TWO_THIRDS).f1, 4),
            "f1_t1": round(score_frames(truths, pred, 1.0).f1, 4),
            "frames": len(val),
        }
    model_id = f"growl-{args.config}-{'+'.join(Path(a).stem if Path(a).is_file() else a for a in args.data)}-seed{args.seed}"
    sha = checkpoint.save(out, result.net, config, result.threshold, {"model_id": model_id})
    manifest = {
        "model_id": model_id,
        "model_file": out.name,
        "sha256": sha,
        "size_bytes": out.stat().st_size,
        "format": checkpoint.FORMAT,
        "configuration": args.config,
        "config": config.to_dict(),
        "hyperparameters": {
            "epochs": epochs or config.epochs,
            "seed": args.seed,
            "lr": config.lr,
            "batch_size": config.batch_size,
            "hidden": config.hidden,
        },
        "threshold": result.threshold,
        "threshold_source": "validation" if config.threshold is None else "configuration",
        "epoch_kept": result.epoch,
        "members": result.members,  # an ensemble's networks (config.members > 1), each chosen on validation
        "search": search_record,
        "orientation": args.orientation,
        "data": [
            {
                "name": arg,
                "path": portable_path(path),
                "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                "frames_train": len(fit),
                "frames_validation": len(val),
                "train_frames": [fit[0].frame, fit[-1].frame] if fit else [],
                "validation_frames": [val[0].frame, val[-1].frame] if val else [],
            }
            for arg, path, fit, val in parts
        ],
        "protocol": (
            f"each file split in time: first {1 - args.validation_fraction:.0%} of frames train, last "
            f"{args.validation_fraction:.0%} validation (checkpoint and threshold chosen on validation only). "
            "Every frame of these files was seen in training or validation: never score this model on them."
        ),
        "validation": {"all": result.validation, "per_file": per_file},
        "training_seconds": round(result.seconds, 1),
        "git_commit": git_commit(),
        "torch": torch.__version__,
        "command": "python -m services.grouper train "
        + portable_command(sys.argv[2:] if sys.argv[1:2] == ["train"] else sys.argv[1:]),
        "created": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    manifest_path = out.with_suffix(".json")
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {out} ({manifest['size_bytes']} bytes, sha256 {sha[:12]}...) and {manifest_path}")
    print(json.dumps(manifest["validation"]["per_file"]))
    return 0
