"""The ``growl-variants`` section of docs/RESULTS.md: candidate changes to ``best`` over training seeds.

    python -m benchmarks.make_results --section growl-variants

Each configuration of ``growl.config.VARIANTS``, with ``best`` and ``best-single`` beside it, runs the
seed study of the ``growl-seeds`` section (the same settings, protocols and seeds) and the cross-dataset
transfer settings. Runs are stored by ``benchmarks.growl_seed_runs``: adding a candidate runs only that
candidate, and the rows ``best`` shares with the growl-seeds section are one run.

Environment knobs: GROWL_SEEDS [5] training seeds, VARIANT_WORKERS [2] evaluations at once (one core each).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from benchmarks.growl_seed_runs import seed_runs
from benchmarks.results_grouping import SETTINGS, command
from benchmarks.results_growl import SEEDS, TRANSFER_TARGETS, TRANSFER_TRAIN, _setting, mean_std_cell
from services.grouper.growl.config import ABLATIONS, VARIANTS

# what each candidate is compared with: ``best`` and the one network it merges
REFERENCES = ("best", "best-single")
LABELS = {name: label for name, (label, _) in {**ABLATIONS, **VARIANTS}.items()}


def variants_section(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> str:
    names = (*REFERENCES, *VARIANTS)
    settings = [(data, protocol, (train,) if train else ()) for data, protocol, train, _ in SETTINGS]
    settings += [(target, "cross", TRANSFER_TRAIN) for target in TRANSFER_TARGETS]
    jobs = [(name, *setting) for setting in settings for name in names]
    rows, cmds = [], []
    for (name, data, protocol, train), (f23, f1, seconds) in zip(jobs, seed_runs(jobs)):
        transfer = protocol == "cross" and train == TRANSFER_TRAIN
        setting = f"SALSA (ps + cpp) -> {data}" if transfer else _setting(data, protocol, train[0] if train else None)
        label = "GROWL best" if name == "best" else f"{LABELS[name]} (`{name}`)"
        per = ", ".join(f"{a:.3f}" for a in f23)
        rows.append(f"| {setting} | {label} | {mean_std_cell(f23)} | {mean_std_cell(f1)} | {per} |")
        cmds.append(f"    {command('growl', {} if name == 'best' else {'config': name}, SEEDS, data, protocol, train, 'head')}   # {seconds:.0f} s")
        log(f"variant {name} {setting}: {np.mean(f23):.3f} / {np.mean(f1):.3f}")
    return "\n".join(
        [
            "## Candidate changes to GROWL best, over training seeds",
            "",
            f"`best`, the one network it merges (`best-single`) and each candidate over {SEEDS} training seeds, on the "
            "seed study's settings and the cross-dataset transfer settings (train on both SALSA sessions): per seed the "
            "protocol's mean F1 (over folds), then mean ± std over seeds; all on the same splits and seeds. A candidate "
            "joins `best` only with every section that reports `best` regenerated and the bundled model retrained. "
            "`best` adopted the seed ensemble (`best-single` merged three times) this way, for the issue's seed-stability "
            "target: compare the spread of the two rows of each setting.",
            "",
            f"Generated with GROWL_SEEDS={SEEDS} (benchmarks/results_variants.py; runs stored by benchmarks/growl_seed_runs.py).",
            "",
            "| setting | configuration | F1 @2/3 | F1 @1 | per seed @2/3 |",
            "| --- | --- | --- | --- | --- |",
            *rows,
            "",
            *cmds,
        ]
    )
