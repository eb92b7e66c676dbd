"""Perception speed: synthetic rendering, detector backends, orientation inference, placement.

    python -m benchmarks.bench_perception [--repeats N] [--json]

Prints medians (ms). Rendering and detection run over the frames of synthetic scenes with seeds
1000..; orientation inference is timed per crop at batch 1 and batched (a frame's people at once).
torch runs with one thread by default (``--threads``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(times)


def _detect_next_frame(backend: Any, frames: list[Any]) -> Callable[[], None]:
    """A call that runs ``backend`` on the next of ``frames`` each time it is made. The backend and the
    frame iterator are bound here, not taken from the caller's loop, so each call times its own backend."""
    remaining = iter(frames)

    def detect_next() -> None:
        f = next(remaining)
        backend.detect(f.rgb, f.depth_mm, f.camera, truth_boxes=f.boxes)

    return detect_next


def measure(repeats: int = 20, backends: tuple[str, ...] = ("depth", "truth", "hog"), threads: int = 1) -> dict:
    from common.synthetic import synthetic_scene
    from services.detector.backends import make_backend
    from services.orientation.orientation_model import OrientationModel
    from services.orientation.placement import place
    from services.orientation.preprocess import crop_depth

    # one thread: a frame's few crops gain nothing from more, and on shared cores extra OpenMP
    # threads only wait for each other
    torch.set_num_threads(threads)
    out: dict = {"repeats": repeats, "torch_threads": torch.get_num_threads()}
    seeds = iter(range(1000, 1000 + 10 * repeats))
    out["render_640x480_ms"] = _median_ms(lambda: synthetic_scene(next(seeds)), repeats)
    out["render_640x480_half_res_ms"] = _median_ms(lambda: synthetic_scene(next(seeds), scale=0.5), repeats)
    frames = [synthetic_scene(1000 + k) for k in range(repeats)]
    for name in backends:
        detect_next = _detect_next_frame(make_backend(name), frames * 3)
        out[f"detect_{name}_ms_per_frame"] = _median_ms(detect_next, min(repeats, len(frames) * 3 - 1))
    est = OrientationModel.load()
    f = frames[0]
    boxes = list(f.boxes.values())
    crops = np.stack([crop_depth(f.depth_mm, b, mode=est.crop_mode) for b in boxes])
    one = crops[:1]
    out["orientation_model"] = est.model_id
    out["orientation_flip_tta"] = est.flip_tta
    out["orientation_ms_per_crop_batch1"] = _median_ms(lambda: est.predict_crops(one), repeats * 5)
    out["orientation_ms_per_crop_batch1_no_tta"] = _median_ms(lambda: est.predict_crops(one, flip_tta=False), repeats * 5)
    out["orientation_ms_per_crop_batched"] = _median_ms(lambda: est.predict_crops(crops), repeats * 2) / len(crops)
    out["orientation_batch_size"] = len(crops)
    out["orientation_predict_frame_ms"] = _median_ms(lambda: est.predict(f.depth_mm, boxes), repeats * 2)
    try:
        fast = OrientationModel.load(runtime="cv2")
    except (FileNotFoundError, ValueError):
        fast = None
    if fast is not None:
        out["orientation_cv2_ms_per_crop_batch1"] = _median_ms(lambda: fast.predict_crops(one), repeats * 5)
        out["orientation_cv2_ms_per_crop_batch1_no_tta"] = _median_ms(
            lambda: fast.predict_crops(one, flip_tta=False), repeats * 5
        )
    phis = np.zeros(len(boxes))
    from services.detector.backends import Detection

    dets = [Detection(b, 1.0) for b in boxes]
    out["placement_ms_per_frame"] = _median_ms(lambda: place(f.depth_mm, dets, f.camera, phis), repeats * 5)
    return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in out.items()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="perception speed benchmark (medians, ms)")
    p.add_argument("--repeats", type=int, default=20)
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    result = measure(args.repeats, threads=args.threads)
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:40s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
