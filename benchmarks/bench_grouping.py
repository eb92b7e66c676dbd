"""Per-frame inference time of every grouping method versus crowd size, on one CPU core.

    python -m benchmarks.bench_grouping [--sizes 6 18 50 100 200] [--frames 15]

Scenes are random F-formation-like layouts (``benchmarks.random_layouts.random_scene``): groups of 2–5 people on a circle of
radius 0.6–1.0 m around an o-space centre, facing it with ±20° noise, plus singletons; centres are
spread over a square that grows with n so that density stays SALSA-like. Learned methods are fitted
first (REFORM on SALSA poster session: first 60 % train, next 20 % validation — once per
classifier kind as well as with its own selection; GCFF uses its Cocktail Party preset, proximity
its default 1.5 m). GROWL is timed if ``make_method("growl")`` loads. Prints the median over
``--frames`` scenes per size, in milliseconds.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: must be set before numpy is imported

import argparse
import statistics
import sys
import time

import numpy as np

from benchmarks.random_layouts import random_scene
from common.paths import dataset_file
from common.scene_io import read_frames
from services.grouper.methods import make_method

SIZES = (6, 18, 50, 100, 200)


def _methods():
    """(label, fitted estimator) pairs; GROWL only if it loads."""
    salsa = read_frames(dataset_file("salsa_ps"))
    a, b = int(0.6 * len(salsa)), int(0.8 * len(salsa))
    train, val = salsa[:a], salsa[a:b]
    out = [("gcff", make_method("gcff", preset="cocktail_party"))]
    reform = make_method("reform").fit(train, val)
    out.append((f"reform (selected: {reform.model_id})", reform))
    for kind in ("logistic", "knn", "trees"):
        est = make_method("reform", classifier=kind).fit(train, val)
        out.append((f"reform {est.model_id}", est))
    out.append(("proximity", make_method("proximity")))
    out.append(("one-group", make_method("one-group")))
    try:
        out.append(("growl", make_method("growl")))
    except Exception as exc:  # not trained or not importable yet: report, do not fail
        print(f"growl not timed: {type(exc).__name__}: {exc}", file=sys.stderr)
    return out


def timing_data(sizes=SIZES, frames: int = 15) -> dict:
    """Median per-frame ``predict`` time (ms) per method and crowd size (a method that fails is kept with its error)."""
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    rng = np.random.default_rng(0)
    scenes = {n: [random_scene(rng, n, f"n{n}_{k}") for k in range(frames)] for n in sizes}
    rows = []
    for label, est in _methods():
        try:
            est.predict(scenes[sizes[0]][0])  # warm-up (imports, lazy model loading)
        except Exception as exc:  # e.g. GROWL without a trained model: report it, time the rest
            rows.append({"method": label, "unavailable": f"{type(exc).__name__}: {exc}"})
            continue
        medians = []
        for n in sizes:
            est.predict(scenes[n][0])  # warm-up per size
            times = []
            for frame in scenes[n]:
                t0 = time.perf_counter()
                est.predict(frame)
                times.append(1000.0 * (time.perf_counter() - t0))
            medians.append(statistics.median(times))
        rows.append({"method": label, "ms": medians})
    return {"sizes": list(sizes), "frames": frames, "rows": rows}


def timing_table(data: dict) -> list[str]:
    """Markdown table lines of :func:`timing_data`."""
    sizes = data["sizes"]
    lines = [
        "| method | " + " | ".join(f"n={n}" for n in sizes) + " |",
        "|" + " --- |" * (len(sizes) + 1),
    ]
    for r in data["rows"]:
        if "unavailable" in r:
            lines.append(f"| {r['method']} | unavailable: {r['unavailable']} |")
        else:
            lines.append(f"| {r['method']} | " + " | ".join(f"{v:.2f}" for v in r["ms"]) + " |")
    return lines


def speed_data() -> dict:
    """Builder of the ``grouping-speed`` section (about a minute of one core)."""
    return timing_data()


def speed_section(data: dict) -> str:
    """The ``grouping-speed`` section of docs/RESULTS.md."""
    return "\n".join(
        [
            "## Grouping inference time",
            "",
            f"Median per-frame `predict` time in milliseconds over {data['frames']} random F-formation layouts per size, one",
            "core (OMP/BLAS threads = 1, torch threads = 1), on the shared development machine (other jobs",
            "were running, so treat differences under ~2x as noise). Measured by",
            "`python -m benchmarks.bench_grouping` (this section: `python -m benchmarks.make_results --section grouping-speed`).",
            "REFORM is fitted on salsa_ps (60 % train / 20 % validation); its KNN variant searches a 10 000-pair",
            "training subsample with scikit-learn's KD-tree. GROWL is the bundled `best` model; it scores only pairs within",
            "6 m (sparse inference, `services/grouper/growl/inference.py`), which gives the same groups as",
            "scoring every pair (tests/test_growl_sparse.py).",
            "",
            *timing_table(data),
        ]
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--frames", type=int, default=15, help="scenes per size (median reported)")
    args = parser.parse_args(argv)
    print("median per-frame inference time, ms, one core (OMP/BLAS threads = 1, torch threads = 1)")
    for line in timing_table(timing_data(tuple(args.sizes), args.frames)):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
