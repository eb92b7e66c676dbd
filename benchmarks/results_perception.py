"""The ``perception`` section of docs/RESULTS.md: detector backends, orientation network, speed, and
the synthetic end-to-end pipeline. Every figure is computed here, with the CLI command that gives it.
"""

from __future__ import annotations

import time
from typing import Any

from common.paths import fixtures_dir

NICR_ARG = "../shared/fixtures/nicr_orientation_examples"

DETECTOR_BACKENDS = ("depth", "hog", "truth")
DETECTOR_SCENES, DETECTOR_SEED = 50, 1000
SYNTH_CROPS, SYNTH_SEED = 1000, 12345
PIPELINE_SCENES, PIPELINE_SEED, VAL_SCENES, VAL_SEED = 40, 20000, 20, 30000
PIPELINE_BACKENDS = ("truth", "depth")
PIPELINE_METHODS = ("gcff", "proximity", "growl")
SPEED_KEYS = (
    ("render_640x480_ms", "synthetic frame render, 640x480"),
    ("render_640x480_half_res_ms", "synthetic frame render, half-resolution ray casting"),
    ("detect_depth_ms_per_frame", "depth detector, per frame"),
    ("detect_hog_ms_per_frame", "hog detector, per frame"),
    ("orientation_ms_per_crop_batch1", "orientation, one crop (as deployed, incl. TTA if on)"),
    ("orientation_ms_per_crop_batch1_no_tta", "orientation, one crop, no TTA"),
    ("orientation_ms_per_crop_batched", "orientation, per crop in a batch of {orientation_batch_size}"),
    ("orientation_cv2_ms_per_crop_batch1", "orientation via cv2.dnn (ONNX), one crop, incl. TTA if on"),
    ("orientation_cv2_ms_per_crop_batch1_no_tta", "orientation via cv2.dnn (ONNX), one crop, no TTA"),
    ("placement_ms_per_frame", "placement, per frame"),
)


def _detectors() -> list[dict[str, Any]]:
    from services.detector.backends import make_backend
    from services.detector.evaluation import evaluate_backend, evaluation_scenes

    rows = []
    for name in DETECTOR_BACKENDS:
        s = evaluate_backend(make_backend(name), evaluation_scenes(DETECTOR_SCENES, DETECTOR_SEED)).as_dict()
        rows.append(
            {
                "backend": name,
                **{
                    k: s[k]
                    for k in ("recall", "precision", "true_positives", "false_positives", "false_negatives", "ms_per_frame")
                },
                "command": f"python -m services.detector evaluate --backend {name} --scenes {DETECTOR_SCENES} "
                f"--seed {DETECTOR_SEED} --json",
            }
        )
    return rows


def _orientation() -> dict[str, Any]:
    from services.orientation.dataset import load_crop_folder, make_synthetic_crops
    from services.orientation.metrics import orientation_scores
    from services.orientation.orientation_model import OrientationModel

    est = OrientationModel.load()
    rows = []
    x, y = make_synthetic_crops(SYNTH_CROPS, SYNTH_SEED, mode=est.crop_mode)
    rows.append(
        {
            "data": f"fresh synthetic crops (seed {SYNTH_SEED})",
            **orientation_scores(est.predict_crops(x), y),
            "command": f"python -m services.orientation evaluate --synthetic {SYNTH_CROPS} --seed {SYNTH_SEED} --json",
        }
    )
    nicr = fixtures_dir() / "nicr_orientation_examples"
    for use_mask, label in (
        (False, "real NICR Kinect crops, own depth mask (as at run time)"),
        (True, "real NICR crops, data set's person mask"),
    ):
        x, y, _ = load_crop_folder(nicr, use_mask=use_mask, mode=est.crop_mode)
        rows.append(
            {
                "data": label,
                **orientation_scores(est.predict_crops(x), y),
                "command": f"python -m services.orientation evaluate --crops {NICR_ARG}"
                f"{' --use-mask' if use_mask else ''} --json",
            }
        )
    manifest = est.manifest
    recipe = manifest.get("recipe", {})
    return {
        "model_id": est.model_id,
        "bytes": manifest.get("bytes", "?"),
        "flip_tta": bool(est.flip_tta),
        "made_by": manifest.get("made_by", "?"),
        "train_seconds": recipe.get("train_seconds", "?"),
        "best_epoch": recipe.get("best_epoch", "?"),
        "rows": rows,
    }


def _speed() -> dict[str, Any]:
    from benchmarks.bench_perception import measure

    return measure(repeats=15)


def _pipeline() -> dict[str, Any]:
    from services.detector.backends import make_backend
    from services.grouper.methods import make_method
    from services.orientation.orientation_model import OrientationModel
    from services.pipeline.cli.evaluate import should_fit
    from services.pipeline.scoring import perceive_scenes, score_pipeline

    est = OrientationModel.load()
    rows, cmds = [], []
    test = range(PIPELINE_SEED, PIPELINE_SEED + PIPELINE_SCENES)
    val = range(VAL_SEED, VAL_SEED + VAL_SCENES)
    for backend_name in PIPELINE_BACKENDS:
        backend = make_backend(backend_name)
        frames = perceive_scenes(test, backend, est)
        val_frames = [f.perceived for f in perceive_scenes(val, backend, est)]
        for method_name in PIPELINE_METHODS:
            try:
                method = make_method(method_name)
            except Exception as exc:  # e.g. GROWL not trained yet: say so in the table
                rows.append({"detector": backend_name, "method": method_name, "unavailable": type(exc).__name__})
                continue
            if should_fit(method_name, "auto"):  # baselines tune on validation scenes; GROWL uses its bundled model
                method.fit(val_frames, validation=val_frames)
            r = score_pipeline(frames, method)
            p = r["perception"]
            rows.append(
                {
                    "detector": backend_name,
                    "method": method_name,
                    **{k: r[k]["f1"] for k in ("detected_T2/3", "all_T2/3", "detected_T1", "all_T1")},
                    **{k: p[k] for k in ("detected", "people", "false_positives", "orientation_mae_deg", "position_median_m")},
                }
            )
        cmds.append(
            f"python -m services.pipeline evaluate --backends {backend_name} --method METHOD --scenes {PIPELINE_SCENES} "
            f"--seed {PIPELINE_SEED} --val-scenes {VAL_SCENES} --val-seed {VAL_SEED} --json"
        )
    return {
        "val_scenes": VAL_SCENES,
        "val_seed": VAL_SEED,
        "scenes": PIPELINE_SCENES,
        "methods": list(PIPELINE_METHODS),
        "rows": rows,
        "commands": cmds,
    }


def perception_data() -> dict[str, Any]:
    """Builder of the ``perception`` section (about half a minute to two minutes of one core)."""
    t0 = time.perf_counter()
    data = {"detectors": _detectors(), "orientation": _orientation(), "speed": _speed(), "pipeline": _pipeline()}
    return {**data, "seconds": time.perf_counter() - t0}


def _detector_lines(rows: list[dict[str, Any]]) -> list[str]:
    lines = ["| backend | recall | precision | TP | FP | FN | ms/frame (median) |", "| --- | --- | --- | --- | --- | --- | --- |"]
    lines += [
        f"| {s['backend']} | {s['recall']:.3f} | {s['precision']:.3f} | {s['true_positives']} | {s['false_positives']} | "
        f"{s['false_negatives']} | {s['ms_per_frame']:.1f} |"
        for s in rows
    ]
    return [*lines, "", "Commands:", "", "```", *(s["command"] for s in rows), "```"]


def _orientation_lines(o: dict[str, Any]) -> list[str]:
    intro = [
        f"Model `{o['model_id']}` (`models/orientation/`, {o['bytes']} bytes, flip TTA "
        f"{'on' if o['flip_tta'] else 'off'} as chosen on synthetic validation), trained by "
        f"`{o['made_by']}` in {o['train_seconds']} s "
        f"(best epoch {o['best_epoch']} by synthetic-validation MAE).",
        "",
    ]
    rows = ["| data | MAE (deg) | median (deg) | flips > 90 deg | n |", "| --- | --- | --- | --- | --- |"]
    rows += [f"| {s['data']} | {s['mae_deg']} | {s['median_deg']} | {s['flips']} | {s['n']} |" for s in o["rows"]]
    return intro + rows + ["", "Commands:", "", "```", *(s["command"] for s in o["rows"]), "```"]


def _speed_lines(m: dict[str, Any]) -> list[str]:
    rows = ["| what | median ms |", "| --- | --- |"]
    rows += [f"| {label.format(**m)} | {m[k]:.2f} |" for k, label in SPEED_KEYS if k in m]
    return [f"torch threads: {m['torch_threads']}.", "", *rows, "", "Command: `python -m benchmarks.bench_perception --json`"]


def _pipeline_lines(p: dict[str, Any]) -> list[str]:
    rows = [
        "| detector | method | F1 detected only (T=2/3) | F1 all people (T=2/3) | F1 detected (T=1) | F1 all (T=1) | "
        "found / people | FP | orientation MAE (deg) | position median (m) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in p["rows"]:
        if "unavailable" in r:
            rows.append(f"| {r['detector']} | {r['method']} | not available ({r['unavailable']}) | | | | | | | |")
            continue
        rows.append(
            f"| {r['detector']} | {r['method']} | {r['detected_T2/3']:.3f} | {r['all_T2/3']:.3f} | "
            f"{r['detected_T1']:.3f} | {r['all_T1']:.3f} | {r['detected']}/{r['people']} | {r['false_positives']} | "
            f"{r['orientation_mae_deg']} | {r['position_median_m']} |"
        )
    note = [
        "Synthetic scenes (F-formations, singletons, walkers, furniture, walls; Kinect-like depth noise). Methods are fitted "
        f"on {p['val_scenes']} validation scenes (seeds {p['val_seed']}..) pushed through the same perception, scored on "
        f"{p['scenes']} others; GROWL uses its bundled model (trained on the real data sets), not refitted. "
        "'Detected only': ground truth cut to the people found; 'all': the full truth.",
        "",
    ]
    return (
        note
        + rows
        + ["", "Commands (one per detector, METHOD in " + ", ".join(p["methods"]) + "):", "", "```", *p["commands"], "```"]
    )


def perception_section(data: dict[str, Any]) -> str:
    parts = [
        "## Perception (synthetic RGB-D scenes, NICR real crops)",
        "",
        "### Person detection (synthetic scenes, IoU >= 0.4)",
        "",
        *_detector_lines(data["detectors"]),
        "",
        "### Body orientation (biternion CNN on depth crops)",
        "",
        *_orientation_lines(data["orientation"]),
        "",
        "### Speed (this machine, 2 shared cores)",
        "",
        *_speed_lines(data["speed"]),
        "",
        "### End to end: detector -> orientation -> placement -> groups (Setti F1)",
        "",
        *_pipeline_lines(data["pipeline"]),
        "",
    ]
    parts.append(f"_Section generated in {data['seconds']:.0f} s by `python -m benchmarks.make_results --section perception`._")
    return "\n".join(parts)
