"""Does sparse GROWL inference change any groups? Dense versus sparse on every frame of the shared datasets.

    python -m benchmarks.check_growl_sparse [--model FILE] [--cutoffs 4 5 6] [--crowds 30]

For the bundled model (or ``--model``), scores every frame of salsa_ps, salsa_cpp, cocktail_party
and coffeebreak, plus ``--crowds`` random F-formation layouts of 50, 100 and 200 people, once
densely (every pair) and once sparsely at each cut-off (only pairs within it; the rest get
probability 0), and counts the frames whose groups differ at each threshold of the training
validation grid. Prints the largest probability difference on the scored pairs as well (float
rounding only). Exit status 1 if the default cut-off (``inference.PAIR_CUTOFF``) changes any frame
at the model's own threshold. Re-run it after retraining the shipped model.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: must be set before numpy is imported

import argparse
import sys

import numpy as np
import torch

from benchmarks.random_layouts import random_scene
from common.paths import dataset_file
from common.scene_io import read_frames
from services.grouper.growl.features import frame_arrays
from services.grouper.growl.inference import PAIR_CUTOFF, directed_probabilities, groups_from_probabilities, sparse_cutoff
from services.grouper.growl.training import THRESHOLD_GRID
from services.grouper.methods import make_method

DATASETS = ("salsa_ps", "salsa_cpp", "cocktail_party", "coffeebreak")


def _canonical(groups) -> list[list[str]]:
    return sorted(sorted(g) for g in groups)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="", help="GROWL model file (default: the bundled model)")
    parser.add_argument("--cutoffs", type=float, nargs="+", default=[PAIR_CUTOFF], help="cut-offs to check, metres")
    parser.add_argument("--crowds", type=int, default=30, help="random layouts per crowd size (50, 100, 200)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    est = make_method("growl", model=args.model)
    est.predict(random_scene(np.random.default_rng(1), 6))  # loads the model
    net, config, own = est._net, est.growl_config, est.threshold_used
    if sparse_cutoff(config) is None:
        print(f"model {est.model_id}: its configuration runs dense (no sparse inference to check)")
        return 0
    sets = {name: read_frames(dataset_file(name)) for name in DATASETS}
    rng = np.random.default_rng(0)
    for n in (50, 100, 200):
        sets[f"random crowds n={n}"] = [random_scene(rng, n, f"n{n}_{k}") for k in range(args.crowds)]
    thresholds = sorted(set(THRESHOLD_GRID) | {round(own, 2)})
    print(
        f"model `{est.model_id}` (sha256 {est.sha256[:12]}), own threshold {own:.2f}; thresholds checked: "
        f"{thresholds[0]:.2f}..{thresholds[-1]:.2f} ({len(thresholds)})"
    )
    print("")
    print(
        "| data | cut-off (m) | frames | max abs. prob. difference (scored pairs) | frames changed at own threshold "
        "| thresholds with any change |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    failed = False
    for name, frames in sets.items():
        scenes = [frame_arrays(f) for f in frames]
        dense = directed_probabilities(net, config, scenes, cutoff=None)
        dense_groups = {
            t: [_canonical(groups_from_probabilities(f.ids, p, config, t)) for f, p in zip(frames, dense)] for t in thresholds
        }
        for cutoff in args.cutoffs:
            sparse = directed_probabilities(net, config, scenes, cutoff=cutoff)
            diff = max(float(np.abs(a - b)[b > 0].max(initial=0.0)) for a, b in zip(dense, sparse))
            changed = {}
            for t in thresholds:
                k = sum(
                    _canonical(groups_from_probabilities(f.ids, p, config, t)) != g
                    for f, p, g in zip(frames, sparse, dense_groups[t])
                )
                if k:
                    changed[t] = k
            at_own = changed.get(round(own, 2), 0)
            failed |= cutoff == PAIR_CUTOFF and at_own > 0
            listed = ", ".join(f"{t:.2f} ({k})" for t, k in changed.items()) or "none"
            print(f"| {name} | {cutoff:g} | {len(frames)} | {diff:.1e} | {at_own} | {listed} |", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
