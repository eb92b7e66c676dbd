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

import numpy as np

from benchmarks.results_grouping import DATA_ARG, DATASETS
from common.scene import Frame
from common.scene_io import read_frames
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

_cache: dict[str, list[Frame]] = {}


def _frames(name: str) -> list[Frame]:
    if name not in _cache:
        _cache[name] = read_frames(DATASETS / name / "frames.jsonl")
    return _cache[name]


def _per_seed_means(result: dict[str, Any], key: str) -> list[float]:
    """The protocol's F1 per training seed (mean over folds), for a mean ± std over seeds."""
    by_seed: dict[int, list[float]] = {}
    for run in result["runs"]:
        by_seed.setdefault(int(run.get("seed", 0)), []).append(run["scores"][key]["f1"])
    return [float(np.mean(v)) for _, v in sorted(by_seed.items())]


def _cell(values: list[float]) -> str:
    a = np.asarray(values)
    return f"{a.mean():.3f} ± {a.std(ddof=1):.3f}" if a.size > 1 else f"{a.mean():.3f}"


def _command(method: str, params: dict[str, Any], target: str, protocol: str, train: str | None, aux: tuple[str, ...],
             seeds: int | None) -> str:
    parts = ["python -m services.grouper evaluate", f"--method {method}", f"--data {DATA_ARG.format(name=target)}"]
    if train:
        parts.append(f"--train {DATA_ARG.format(name=train)}")
    parts += [f"--protocol {protocol}", "--auxiliary " + " ".join(DATA_ARG.format(name=a) for a in aux), f"--repeat {REPEAT}"]
    if seeds:
        parts.append(f"--seeds {seeds}")
    parts += [f"--set {k}={v}" for k, v in params.items()]
    return " ".join(parts)


def auxiliary_section(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> str:
    wanted = os.environ.get("AUX_SETTINGS", "")
    rows, cmds = [], []
    for target, protocol, train, aux in SETTINGS:
        if wanted and target not in wanted.split(","):
            continue
        auxiliary = [f for name in aux for f in _frames(name)]
        setting = f"{target} ({protocol}{', trained on ' + train if train else ''}) + {', '.join(aux)}"
        for label, method, params in METHODS:
            seeds = SEEDS if method == "growl" else None
            t0 = time.perf_counter()
            res = evaluate(method, _frames(target), protocol, params, _frames(train) if train else None, seeds,
                           auxiliary=auxiliary, repeat=REPEAT)
            f23, f1 = _per_seed_means(res, "T=2/3"), _per_seed_means(res, "T=1")
            rows.append(f"| {setting} | {label} | {_cell(f23)} | {_cell(f1)} | {len(f23)} |")
            cmds.append(f"    {_command(method, params, target, protocol, train, aux, seeds)}   # {time.perf_counter() - t0:.0f} s")
            log(f"auxiliary {target} {label}: {_cell(f23)} / {_cell(f1)}")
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
