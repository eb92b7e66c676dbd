"""GROWL speed on one CPU core: inference per frame versus crowd size, and training times.

    python -m benchmarks.bench_growl [--sizes 6 18 50 100 200] [--frames 40] [--no-training] [--model FILE ...]

Inference: the bundled default model (``make_method("growl")``), and each ``--model`` file after it, on
the random F-formation layouts of ``bench_grouping.random_scene``; the median total ``predict`` time is
split into the network (features + forward pass) and the grouping step; the CPU time of the one working thread for the same
``predict`` call is printed beside it (it leaves out time spent waiting for a core on a shared
machine). Training: one paper-protocol run (``paper`` configuration, 60 % of salsa_ps, its 5-seed
split 0), the ``best`` configuration on the same frames, and the shipped default model (``best`` on
all four datasets), next to the fitting time of GCFF (its validation grid) and REFORM (its classifier
selection) on the same paper-protocol frames. Medians; one core.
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
import torch

from benchmarks.bench_grouping import random_scene
from common.paths import dataset_file
from common.scene_io import read_frames
from services.grouper.growl.config import get_config
from services.grouper.growl.features import frame_arrays
from services.grouper.growl.inference import directed_probabilities, groups_from_probabilities
from services.grouper.growl.training import planned_epochs
from services.grouper.methods import make_method
from services.grouper.protocols import paper_splits, temporal_holdout

SIZES = (6, 18, 50, 100, 200)


def inference_data(sizes=SIZES, frames: int = 40, model: str = "") -> dict:
    """Median per-frame ``predict`` time of a GROWL model (the bundled one by default) per crowd size,
    split into network and grouping, with the working thread's CPU time."""
    est = make_method("growl", model=model)
    est.predict(random_scene(np.random.default_rng(1), 6))  # loads the model (model_id, sha256)
    rng = np.random.default_rng(0)
    rows = []
    for n in sizes:
        scenes = [random_scene(rng, n, f"n{n}_{k}") for k in range(frames)]
        est.predict(scenes[0])  # warm-up
        total, net, grp, cpu = [], [], [], []
        for f in scenes:
            c0 = time.thread_time()
            t0 = time.perf_counter()
            est.predict(f)
            t1 = time.perf_counter()
            cpu.append(1000 * (time.thread_time() - c0))
            d = directed_probabilities(est.network_, est.growl_config, [frame_arrays(f)])[0]
            t2 = time.perf_counter()
            groups_from_probabilities(f.ids, d, est.growl_config, est.threshold_used)
            t3 = time.perf_counter()
            total.append(1000 * (t1 - t0))
            net.append(1000 * (t2 - t1))
            grp.append(1000 * (t3 - t2))
        rows.append(
            {
                "people": n,
                "total_ms": statistics.median(total),
                "network_ms": statistics.median(net),
                "grouping_ms": statistics.median(grp),
                "cpu_ms": statistics.median(cpu),
            }
        )
    return {
        "model_id": est.model_id,
        "sha256": est.sha256,
        "threshold": float(est.threshold_used),
        "frames": frames,
        "rows": rows,
    }


def inference_lines(data: dict) -> list[str]:
    """The markdown of :func:`inference_data`: the model, then one table row per crowd size."""
    return [
        f"model `{data['model_id']}` (sha256 {data['sha256'][:12]}), threshold {data['threshold']:.2f}",
        "",
        "| people | predict total (ms) | network (ms) | grouping (ms) | predict CPU time (ms) |",
        "| --- | --- | --- | --- | --- |",
        *(
            f"| {r['people']} | {r['total_ms']:.2f} | {r['network_ms']:.2f} | {r['grouping_ms']:.2f} | {r['cpu_ms']:.2f} |"
            for r in data["rows"]
        ),
    ]


def _fit_seconds(method: str, train, val, **params) -> float:
    t0 = time.perf_counter()
    make_method(method, **params).fit(train, val)
    return time.perf_counter() - t0


def training_data() -> dict:
    """Wall time of one ``fit`` of each method on the paper-protocol frames, and of the shipped model's recipe."""
    torch.set_num_threads(1)
    ps = read_frames(dataset_file("salsa_ps"))
    split = paper_splits(ps, seeds=1)[0]
    rows = []
    for label, method, params in (
        ("GROWL paper configuration, one paper-protocol run", "growl", {"config": "paper"}),
        ("GROWL best configuration, same frames", "growl", {"config": "best"}),
        ("GCFF (stride/MDL grid on validation)", "gcff", {}),
        ("REFORM (classifier selection on validation)", "reform", {}),
    ):
        plan = _plan(params["config"], len(split.train)) if method == "growl" else None
        rows.append(
            {
                "what": label,
                "frames": [len(split.train), len(split.validation)],
                "plan": plan,
                "seconds": _fit_seconds(method, split.train, split.validation, **params),
            }
        )
    fit, val = [], []
    for name in ("salsa_ps", "salsa_cpp", "cocktail_party", "coffeebreak"):
        a, b = temporal_holdout(read_frames(dataset_file(name)))
        fit += a
        val += b
    secs = _fit_seconds("growl", fit, val, config="best")
    rows.append(
        {
            "what": "GROWL shipped default model (best, 4 datasets)",
            "frames": [len(fit), len(val)],
            "plan": _plan("best", len(fit)),
            "seconds": secs,
        }
    )
    return {"rows": rows}


def training_lines(data: dict) -> list[str]:
    """The markdown table of :func:`training_data`."""
    lines = ["| what | frames (train + validation) | networks x epochs | seconds |", "| --- | --- | --- | --- |"]
    for r in data["rows"]:
        plan = f"{r['plan']['members']} x {r['plan']['epochs']}" if r["plan"] else "-"
        lines.append(f"| {r['what']} | {r['frames'][0]} + {r['frames'][1]} | {plan} | {r['seconds']:.1f} |")
    return lines


def _plan(config_name: str, n_frames: int) -> dict:
    """The networks (``members``) and epochs that training runs for configuration ``config_name`` on ``n_frames`` frames."""
    config = get_config(config_name)
    return {"members": config.members, "epochs": planned_epochs(config, n_frames)}


def training_section(data: dict) -> str:
    """The ``growl-training-time`` section of docs/RESULTS.md (one core, one run of each)."""
    return "\n".join(
        [
            "## GROWL training time",
            "",
            "Wall time of one `fit` on one core (OMP/BLAS threads = 1, torch threads = 1), one run each, on the",
            "shared 2-core development machine. The paper-protocol rows use split 0",
            "of the paper's protocol (a random 60 % of salsa_ps, a fifth of it as validation); GCFF's time is its",
            "stride/MDL grid on the validation frames, REFORM's its classifier and hyperparameter selection. The",
            "last row is the shipped default model's recipe (`best` on all four datasets, the last 20 % of each",
            'as validation; `models/growl/README.md`). "networks x epochs" is what GROWL trains: `members` networks,',
            "each for the configuration's epochs, raised until it has run `min_steps` optimiser steps",
            "(`training.planned_epochs`). Measured by",
            "`python -m benchmarks.bench_growl` (this section: "
            "`python -m benchmarks.make_results --section growl-training-time`).",
            "",
            *training_lines(data),
        ]
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--frames", type=int, default=40, help="random scenes per crowd size")
    parser.add_argument("--no-training", action="store_true", help="skip the training-time measurements")
    parser.add_argument("--model", nargs="*", default=[], help="more GROWL model files to time after the bundled one")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    print("GROWL median per-frame inference time, one core")
    for model in ("", *args.model):
        for line in inference_lines(inference_data(tuple(args.sizes), args.frames, model)):
            print(line, flush=True)
        print(flush=True)
    if not args.no_training:
        print("\ntraining / fitting time, one core")
        for line in training_lines(training_data()):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
