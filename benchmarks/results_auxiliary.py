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
from collections.abc import Callable
from typing import Any

from benchmarks.results_common import cell, command_line, frames, per_seed_means, stat_of
from benchmarks.results_grouping import DATA_ARG, command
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


def auxiliary_data(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> dict[str, Any]:
    """Every method of ``METHODS`` on each setting, trained with the auxiliary datasets (GROWL: AUX_SEEDS seeds)."""
    wanted = os.environ.get("AUX_SETTINGS", "")
    rows: list[dict[str, Any]] = []
    for target, protocol, train, aux in SETTINGS:
        if wanted and target not in wanted.split(","):
            continue
        auxiliary = [f for name in aux for f in frames(name)]
        setting = f"{target} ({protocol}{', trained on ' + train if train else ''}) + {', '.join(aux)}"
        for label, method, params in METHODS:
            seeds = SEEDS if method == "growl" else None
            t0 = time.perf_counter()
            res = evaluate(
                method,
                frames(target),
                protocol,
                params,
                frames(train) if train else None,
                seeds,
                auxiliary=auxiliary,
                repeat=REPEAT,
            )
            f23, f1 = per_seed_means(res, "T=2/3"), per_seed_means(res, "T=1")
            extra = ["--auxiliary " + " ".join(DATA_ARG.format(name=a) for a in aux), f"--repeat {REPEAT}"]
            rows.append(
                {
                    "setting": setting,
                    "method": label,
                    "f1_23": stat_of(f23, keep_values=True),
                    "f1_1": stat_of(f1, keep_values=True),
                    "seeds": len(f23),
                    "command": command(method, params, seeds, target, protocol, train, "head", extra),
                    "seconds": time.perf_counter() - t0,
                }
            )
            log(f"auxiliary {target} {label}: {cell(rows[-1]['f1_23'])} / {cell(rows[-1]['f1_1'])}")
    return {"seeds": SEEDS, "settings": wanted, "repeat": REPEAT, "max_steps": MAX_STEPS, "rows": rows}


def auxiliary_section(data: dict[str, Any]) -> str:
    rows = [f"| {r['setting']} | {r['method']} | {cell(r['f1_23'])} | {cell(r['f1_1'])} | {r['seeds']} |" for r in data["rows"]]
    cmds = [command_line(r["command"], r["seconds"]) for r in data["rows"]]
    wanted, seeds, repeat, max_steps = data["settings"], data["seeds"], data["repeat"], data["max_steps"]
    return "\n".join(
        [
            "## Training with auxiliary datasets",
            "",
            "Every method trained on the target's training part (repeated "
            f"{repeat} times) plus the other shared datasets named in the setting; validation and test parts are the "
            "protocol's own, and the baselines see the same training frames. ± is the std over GROWL training seeds "
            "(per seed: mean over folds); GCFF and REFORM are deterministic here. Compare with the single-dataset rows "
            "of the grouping section. GROWL keeps the optimiser budget of the single-dataset runs "
            f"(`max_steps={max_steps}`), so the extra data is not extra training time.",
            "",
            f"Generated with AUX_SEEDS={seeds}"
            + (f" AUX_SETTINGS={wanted}" if wanted else "")
            + " (benchmarks/results_auxiliary.py).",
            "",
            "| setting | method | F1 @2/3 | F1 @1 | seeds |",
            "| --- | --- | --- | --- | --- |",
            *rows,
            "",
            *cmds,
        ]
    )
