"""The ``perception`` section of docs/RESULTS.md: detector backends, orientation network, speed, and
the synthetic end-to-end pipeline. Every figure is computed here, with the CLI command that gives it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

FIXTURES = Path(__file__).resolve().parents[1].parent / "shared" / "fixtures"
NICR_ARG = "../shared/fixtures/nicr_orientation_examples"

DETECTOR_BACKENDS = ("depth", "hog", "truth")
DETECTOR_SCENES, DETECTOR_SEED = 50, 1000
SYNTH_CROPS, SYNTH_SEED = 1000, 12345
PIPELINE_SCENES, PIPELINE_SEED, VAL_SCENES, VAL_SEED = 40, 20000, 20, 30000
PIPELINE_BACKENDS = ("truth", "depth")
PIPELINE_METHODS = ("gcff", "proximity", "growl")


def _detectors() -> list[str]:
    from services.detector.backends import make_backend
    from services.detector.evaluation import evaluate_backend, evaluation_scenes

    rows = ["| backend | recall | precision | TP | FP | FN | ms/frame (median) |", "| --- | --- | --- | --- | --- | --- | --- |"]
    cmds = []
    for name in DETECTOR_BACKENDS:
        s = evaluate_backend(make_backend(name), evaluation_scenes(DETECTOR_SCENES, DETECTOR_SEED)).as_dict()
        rows.append(f"| {name} | {s['recall']:.3f} | {s['precision']:.3f} | {s['true_positives']} | {s['false_positives']} | "
                    f"{s['false_negatives']} | {s['ms_per_frame']:.1f} |")
        cmds.append(f"python -m services.detector evaluate --backend {name} --scenes {DETECTOR_SCENES} --seed {DETECTOR_SEED} --json")
    return rows + ["", "Commands:", "", "```", *cmds, "```"]


def _orientation() -> list[str]:
    from services.orientation.dataset import load_crop_folder, make_synthetic_crops
    from services.orientation.estimator import OrientationEstimator
    from services.orientation.metrics import orientation_scores

    est = OrientationEstimator.load()
    rows = ["| data | MAE (deg) | median (deg) | flips > 90 deg | n |", "| --- | --- | --- | --- | --- |"]
    cmds = []
    x, y = make_synthetic_crops(SYNTH_CROPS, SYNTH_SEED, mode=est.crop_mode)
    s = orientation_scores(est.predict_crops(x), y)
    rows.append(f"| fresh synthetic crops (seed {SYNTH_SEED}) | {s['mae_deg']} | {s['median_deg']} | {s['flips']} | {s['n']} |")
    cmds.append(f"python -m services.orientation evaluate --synthetic {SYNTH_CROPS} --seed {SYNTH_SEED} --json")
    nicr = FIXTURES / "nicr_orientation_examples"
    for use_mask, label in ((False, "real NICR Kinect crops, own depth mask (as at run time)"), (True, "real NICR crops, data set's person mask")):
        x, y, _ = load_crop_folder(nicr, use_mask=use_mask, mode=est.crop_mode)
        s = orientation_scores(est.predict_crops(x), y)
        rows.append(f"| {label} | {s['mae_deg']} | {s['median_deg']} | {s['flips']} | {s['n']} |")
        cmds.append(f"python -m services.orientation evaluate --crops {NICR_ARG}{' --use-mask' if use_mask else ''} --json")
    manifest = est.manifest
    intro = [f"Model `{est.model_id}` (`models/orientation/`, {manifest.get('bytes', '?')} bytes, flip TTA "
             f"{'on' if est.flip_tta else 'off'} as chosen on synthetic validation), trained by "
             f"`{manifest.get('made_by', '?')}` in {manifest.get('recipe', {}).get('train_seconds', '?')} s "
             f"(best epoch {manifest.get('recipe', {}).get('best_epoch', '?')} by synthetic-validation MAE).", ""]
    return intro + rows + ["", "Commands:", "", "```", *cmds, "```"]


def _speed() -> list[str]:
    from benchmarks.bench_perception import measure

    m = measure(repeats=15)
    keys = [("render_640x480_ms", "synthetic frame render, 640x480"), ("render_640x480_half_res_ms", "synthetic frame render, half-resolution ray casting"),
            ("detect_depth_ms_per_frame", "depth detector, per frame"), ("detect_hog_ms_per_frame", "hog detector, per frame"),
            ("orientation_ms_per_crop_batch1", "orientation, one crop (as deployed, incl. TTA if on)"),
            ("orientation_ms_per_crop_batch1_no_tta", "orientation, one crop, no TTA"),
            ("orientation_ms_per_crop_batched", f"orientation, per crop in a batch of {m['orientation_batch_size']}"),
            ("orientation_cv2_ms_per_crop_batch1", "orientation via cv2.dnn (ONNX), one crop, incl. TTA if on"),
            ("orientation_cv2_ms_per_crop_batch1_no_tta", "orientation via cv2.dnn (ONNX), one crop, no TTA"),
            ("placement_ms_per_frame", "placement, per frame")]
    rows = ["| what | median ms |", "| --- | --- |"] + [f"| {label} | {m[k]:.2f} |" for k, label in keys if k in m]
    return [f"torch threads: {m['torch_threads']}.", ""] + rows + ["", "Command: `python -m benchmarks.bench_perception --json`"]


def _pipeline() -> list[str]:
    from services.detector.backends import make_backend
    from services.grouper.methods import make_method
    from services.orientation.estimator import OrientationEstimator
    from services.orientation.cli.pipeline_eval import should_fit
    from services.orientation.pipeline import perceive_scenes, score_pipeline

    est = OrientationEstimator.load()
    rows = ["| detector | method | F1 detected only (T=2/3) | F1 all people (T=2/3) | F1 detected (T=1) | F1 all (T=1) | found / people | FP | orientation MAE (deg) | position median (m) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    cmds = []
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
                rows.append(f"| {backend_name} | {method_name} | not available ({type(exc).__name__}) | | | | | | | |")
                continue
            if should_fit(method_name, "auto"):  # baselines tune on validation scenes; GROWL uses its bundled model
                method.fit(val_frames, validation=val_frames)
            r = score_pipeline(frames, method)
            p = r["perception"]
            rows.append(f"| {backend_name} | {method_name} | {r['detected_T2/3']['f1']:.3f} | {r['all_T2/3']['f1']:.3f} | "
                        f"{r['detected_T1']['f1']:.3f} | {r['all_T1']['f1']:.3f} | {p['detected']}/{p['people']} | {p['false_positives']} | "
                        f"{p['orientation_mae_deg']} | {p['position_median_m']} |")
        cmds.append(f"python -m services.orientation pipeline-eval --backends {backend_name} --method METHOD --scenes {PIPELINE_SCENES} "
                    f"--seed {PIPELINE_SEED} --val-scenes {VAL_SCENES} --val-seed {VAL_SEED} --json")
    note = ["Synthetic scenes (F-formations, singletons, walkers, furniture, walls; Kinect-like depth noise). Methods are fitted "
            f"on {VAL_SCENES} validation scenes (seeds {VAL_SEED}..) pushed through the same perception, scored on "
            f"{PIPELINE_SCENES} others; GROWL uses its bundled model (trained on the real data sets), not refitted. 'Detected only': ground truth cut to the people found; 'all': the full truth.", ""]
    return note + rows + ["", "Commands (one per detector, METHOD in " + ", ".join(PIPELINE_METHODS) + "):", "", "```", *cmds, "```"]


def perception_section() -> str:
    t0 = time.perf_counter()
    parts = ["## Perception (synthetic RGB-D scenes, NICR real crops)", "",
             "### Person detection (synthetic scenes, IoU >= 0.4)", "", *_detectors(), "",
             "### Body orientation (biternion CNN on depth crops)", "", *_orientation(), "",
             "### Speed (this machine, 2 shared cores)", "", *_speed(), "",
             "### End to end: detector -> orientation -> placement -> groups (Setti F1)", "", *_pipeline(), ""]
    parts.append(f"_Section generated in {time.perf_counter() - t0:.0f} s by `python -m benchmarks.make_results --section perception`._")
    return "\n".join(parts)


if __name__ == "__main__":
    print(json.dumps({"section": perception_section()}))
