"""The ``growl-auxiliary`` section of docs/RESULTS.md: every method trained with other datasets added.

    python -m benchmarks.make_results --section growl-auxiliary

A small dataset (CoffeeBreak: about 70 training frames per fold) gives a graph network little to learn
from. Here each split's training part also holds the other shared datasets (``evaluate --auxiliary``),
with the target's own training frames repeated ``REPEAT`` times; validation and test parts are the
protocol's own, so every choice is still made on the target's validation frames, and a twin of the
evaluated frames (cocktail_party_dante for cocktail_party) is refused by ``protocols.CopyFinder``. The
baselines get exactly the same training frames, on the same splits.

Environment knobs: AUX_SEEDS [3] GROWL training seeds per setting, AUX_SETTINGS [all] comma-separated
target names.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable

from benchmarks.results_grouping import DATA_ARG, command
from benchmarks.results_growl import frames, mean_std_cell, per_seed_means
from services.grouper.evaluation import evaluate

SEEDS = int(os.environ.get("AUX_SEEDS", "3"))
REPEAT = 3
MAX_STEPS = 1500  # GROWL's optimiser budget: best's min_steps, what the single-dataset rows get on small data
# target, protocol, training file for 'cross', auxiliary datasets (never the target or its twin)
SETTINGS: list[tuple[str, str, str | None, tuple[str, ...]]] = [
    ("coffeebreak", "folds5", None, ("salsa_ps", "salsa_cpp", "cocktail_party")),
    ("cocktail_party", "folds5", None, ("salsa_ps", "salsa_cpp", "coffeebreak")),
    ("salsa_cpp", "cross", "salsa_ps", ("cocktail_party", "coffeebreak")),
]
METHODS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("GROWL best", "growl", {"max_steps": MAX_STEPS}),
    ("GCFF", "gcff", {}),
    ("REFORM", "reform", {}),
)


def auxiliary_section(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> str:
    wanted = os.environ.get("AUX_SETTINGS", "")
    rows, cmds = [], []
    for target, protocol, train, aux in SETTINGS:
        if wanted and target not in wanted.split(","):
            continue
        auxiliary = [f for name in aux for f in frames(name)]
        setting = f"{target} ({protocol}{', trained on ' + train if train else ''}) + {', '.join(aux)}"
        for label, method, params in METHODS:
            seeds = SEEDS if method == "growl" else None
            t0 = time.perf_counter()
            res = evaluate(method, frames(target), protocol, params, frames(train) if train else None, seeds,
                           auxiliary=auxiliary, repeat=REPEAT)
            f23, f1 = per_seed_means(res, "T=2/3"), per_seed_means(res, "T=1")
            rows.append(f"| {setting} | {label} | {mean_std_cell(f23)} | {mean_std_cell(f1)} | {len(f23)} |")
            extra = ["--auxiliary " + " ".join(DATA_ARG.format(name=a) for a in aux), f"--repeat {REPEAT}"]
            cmd = command(method, params, seeds, target, protocol, train, "head", extra)
            cmds.append(f"    {cmd}   # {time.perf_counter() - t0:.0f} s")
            log(f"auxiliary {target} {label}: {mean_std_cell(f23)} / {mean_std_cell(f1)}")
    return "\n".join(
        [
            "## Training with auxiliary datasets",
            "",
            "Every method trained on the target's training part (repeated "
            f"{REPEAT} times) plus the other shared datasets named in the setting; validation and test parts are the "
            "protocol's own, and the baselines see the same training frames. ± is the std over GROWL training seeds "
            "(per seed: mean over folds); GCFF and REFORM are deterministic here. Compare with the single-dataset rows "
            "of the grouping section. GROWL keeps the optimiser budget of the single-dataset runs "
            f"(`max_steps={MAX_STEPS}`), so the extra data is not extra training time.",
            "",
            f"Generated with AUX_SEEDS={SEEDS}" + (f" AUX_SETTINGS={wanted}" if wanted else "") + " (benchmarks/results_auxiliary.py).",
            "",
            "| setting | method | F1 @2/3 | F1 @1 | seeds |",
            "| --- | --- | --- | --- | --- |",
            *rows,
            "",
            *cmds,
        ]
    )
