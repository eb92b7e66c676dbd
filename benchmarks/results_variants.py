"""The ``growl-variants`` section of docs/RESULTS.md: candidate changes to ``best`` over training seeds.

    python -m benchmarks.make_results --section growl-variants

Each configuration of ``growl.config.VARIANTS``, with ``best`` and ``best-single`` beside it, runs the
seed study of the ``growl-seeds`` section (the same settings, protocols and seeds) and the cross-dataset
transfer settings. Runs are stored by ``benchmarks.growl_seed_runs``: adding a candidate runs only that
candidate, and the rows ``best`` shares with the growl-seeds section are one run.

Environment knobs: GROWL_SEEDS [5] training seeds, VARIANT_WORKERS [2] evaluations at once (one core each).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.growl_seed_runs import seed_runs
from benchmarks.results_common import SEEDS, cell, command_line, setting_label, stat_of, values_cell
from benchmarks.results_grouping import SETTINGS, command
from benchmarks.results_growl import TRANSFER_TARGETS, TRANSFER_TRAIN
from services.grouper.growl.config import ABLATIONS, VARIANTS

# what each candidate is compared with: ``best`` and the one network it merges
REFERENCES = ("best", "best-single")
LABELS = {name: label for name, (label, _) in {**ABLATIONS, **VARIANTS}.items()}


def variants_data(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> dict[str, Any]:
    """``best``, ``best-single`` and every candidate on every setting, from (or added to) the run store."""
    names = (*REFERENCES, *VARIANTS)
    settings: list[tuple[str, str, tuple[str, ...]]] = [
        (data, protocol, (train,) if train else ()) for data, protocol, train, _ in SETTINGS
    ]
    settings += [(target, "cross", TRANSFER_TRAIN) for target in TRANSFER_TARGETS]
    jobs = [(name, *setting) for setting in settings for name in names]
    rows = []
    for (name, data, protocol, train), (f23, f1, seconds) in zip(jobs, seed_runs(jobs)):
        transfer = protocol == "cross" and tuple(train) == TRANSFER_TRAIN
        setting = f"SALSA (ps + cpp) -> {data}" if transfer else setting_label(data, protocol, train[0] if train else None)
        rows.append(
            {
                "setting": setting,
                "config": name,
                "label": "GROWL best" if name == "best" else f"{LABELS[name]} (`{name}`)",
                "f1_23": stat_of(f23, keep_values=True),
                "f1_1": stat_of(f1),
                "command": command("growl", {} if name == "best" else {"config": name}, SEEDS, data, protocol, train, "head"),
                "seconds": seconds,
            }
        )
        log(f"variant {name} {setting}: {np.mean(f23):.3f} / {np.mean(f1):.3f}")
    return {"seeds": SEEDS, "rows": rows}


def variants_section(data: dict[str, Any]) -> str:
    rows = [
        f"| {r['setting']} | {r['label']} | {cell(r['f1_23'])} | {cell(r['f1_1'])} | {values_cell(r['f1_23'])} |"
        for r in data["rows"]
    ]
    cmds = [command_line(r["command"], r["seconds"]) for r in data["rows"]]
    return "\n".join(
        [
            "## Candidate changes to GROWL best, over training seeds",
            "",
            f"`best`, the one network it merges (`best-single`) and each candidate over {data['seeds']} training seeds, on the "
            "seed study's settings and the cross-dataset transfer settings (train on both SALSA sessions): per seed the "
            "protocol's mean F1 (over folds), then mean ± std over seeds; all on the same splits and seeds. A candidate "
            "joins `best` only with every section that reports `best` regenerated and the bundled model retrained. "
            "`best` adopted the seed ensemble (`best-single` merged three times) this way, for the issue's seed-stability "
            "target: compare the spread of the two rows of each setting.",
            "",
            f"Generated with GROWL_SEEDS={data['seeds']} "
            "(benchmarks/results_variants.py; runs stored by benchmarks/growl_seed_runs.py).",
            "",
            "| setting | configuration | F1 @2/3 | F1 @1 | per seed @2/3 |",
            "| --- | --- | --- | --- | --- |",
            *rows,
            "",
            *cmds,
        ]
    )
