"""The ``growl-synthetic`` section of docs/RESULTS.md: GROWL trained with synthetic F-formations added.

    python -m benchmarks.make_results --section growl-synthetic

Each setting runs GROWL ``best-single`` (one network of ``best``, a third of its training time: the
study asks whether synthetic scenes help the network learn, which an ensemble of such networks does
not change) twice on the same splits and seeds: on the protocol's real training
frames, and on those plus ``SYNTHETIC_FRAMES`` scenes of ``services.grouper.synthetic_formations``
(``evaluate --auxiliary``). Validation and test parts are the protocol's own real frames, so the
threshold and checkpoint are still chosen on real validation frames. Both runs get the same optimiser
budget: the synthetic run is capped at the real run's step count (``training.planned_steps``), so the
extra frames are not extra training time.

Environment knobs: SYNTH_SEEDS [3] GROWL training seeds per setting, SYNTH_SETTINGS [all] comma-separated
target names, SYNTH_WORKERS [2] evaluations run at once (each on one core).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from benchmarks.results_common import cell, command_line, frames, per_seed_means, stat_of
from benchmarks.results_grouping import command
from services.grouper.evaluation import evaluate
from services.grouper.growl.config import get_config
from services.grouper.growl.training import planned_steps
from services.grouper.protocols import make_splits
from services.grouper.synthetic_formations import FormationSampler

SEEDS = int(os.environ.get("SYNTH_SEEDS", "3"))
WORKERS = int(os.environ.get("SYNTH_WORKERS", "2"))
CONFIG = "best-single"
SYNTHETIC_FRAMES, SYNTHETIC_SEED = 2000, 0
SYNTHETIC_FILE = "/tmp/synthetic_formations.jsonl"  # where the reproduce commands put the file
# target, protocol, training files for 'cross', how often the target's own training frames repeat
SETTINGS: list[tuple[str, str, tuple[str, ...], int]] = [
    ("cocktail_party", "cross", ("salsa_ps", "salsa_cpp"), 1),
    ("coffeebreak", "cross", ("salsa_ps", "salsa_cpp"), 1),
    ("salsa_cpp", "cross", ("salsa_ps",), 1),
    ("cocktail_party", "folds5", (), 3),
    ("coffeebreak", "folds5", (), 3),
]


def _params(budget: int, with_synthetic: bool) -> dict[str, object]:
    return {"config": CONFIG, "max_steps": budget} if with_synthetic else {"config": CONFIG}


def _run(
    target: str, protocol: str, train: tuple[str, ...], repeat: int, with_synthetic: bool
) -> tuple[list[float], list[float], float, int]:
    """One evaluation (a worker process): per-seed F1 at 2/3 and 1, seconds, and the step budget."""
    train_frames = [f for name in train for f in frames(name)] or None
    budget = planned_steps(get_config(CONFIG), len(make_splits(protocol, frames(target), train_frames)[0].train))
    aux = FormationSampler().frames(SYNTHETIC_FRAMES, seed=SYNTHETIC_SEED) if with_synthetic else []
    t0 = time.perf_counter()
    res = evaluate(
        "growl",
        frames(target),
        protocol,
        _params(budget, with_synthetic),
        train_frames,
        SEEDS,
        auxiliary=aux,
        repeat=repeat if with_synthetic else 1,
    )
    return per_seed_means(res, "T=2/3"), per_seed_means(res, "T=1"), time.perf_counter() - t0, budget


def synthetic_data(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> dict[str, Any]:
    """Each setting with and without the synthetic scenes, on the same splits, seeds and step budget."""
    wanted = os.environ.get("SYNTH_SETTINGS", "")
    settings = [s for s in SETTINGS if not wanted or s[0] in wanted.split(",")]
    jobs = [(*s, synth) for s in settings for synth in (False, True)]
    with ProcessPoolExecutor(max_workers=max(1, WORKERS)) as pool:
        results = list(pool.map(_run, *zip(*jobs)))
    rows: list[dict[str, Any]] = []
    for (target, protocol, train, repeat, synth), (f23, f1, seconds, budget) in zip(jobs, results):
        setting = f"{target} ({protocol}{', trained on ' + ' + '.join(train) if train else ''})"
        extra = [f"--auxiliary {SYNTHETIC_FILE}", f"--repeat {repeat}"] if synth else []
        rows.append(
            {
                "setting": setting,
                "label": f"+ {SYNTHETIC_FRAMES} synthetic" if synth else "real only",
                "f1_23": stat_of(f23, keep_values=True),
                "f1_1": stat_of(f1, keep_values=True),
                "seeds": len(f23),
                "command": command("growl", _params(budget, synth), SEEDS, target, protocol, train, "head", extra),
                "seconds": seconds,
            }
        )
        log(f"synthetic {setting} {rows[-1]['label']}: {cell(rows[-1]['f1_23'])} / {cell(rows[-1]['f1_1'])}")
    synthesize = (
        f"python -m services.grouper synthesize --frames {SYNTHETIC_FRAMES} --seed {SYNTHETIC_SEED} --out {SYNTHETIC_FILE}"
    )
    return {
        "config": CONFIG,
        "synthetic_frames": SYNTHETIC_FRAMES,
        "seeds": SEEDS,
        "settings": wanted,
        "synthesize_command": synthesize,
        "rows": rows,
    }


def synthetic_section(data: dict[str, Any]) -> str:
    rows = [f"| {r['setting']} | {r['label']} | {cell(r['f1_23'])} | {cell(r['f1_1'])} | {r['seeds']} |" for r in data["rows"]]
    cmds = [command_line(data["synthesize_command"]), *(command_line(r["command"], r["seconds"]) for r in data["rows"])]
    config, n_synthetic, seeds, wanted = data["config"], data["synthetic_frames"], data["seeds"], data["settings"]
    return "\n".join(
        [
            "## GROWL with synthetic F-formations",
            "",
            f"GROWL `{config}` (one network of `best`) trained on the protocol's real training frames, "
            f"and on those plus {n_synthetic} synthetic "
            "scenes (`python -m services.grouper synthesize`, services/grouper/synthetic_formations.py): groups on rings "
            "and arcs around an empty o-space centre, vis-a-vis, L- and V-shaped pairs, people alone and onlookers, "
            "a quarter of the scenes with headings snapped to 45 or 90 degrees. The synthetic run keeps the real "
            "run's optimiser budget (`max_steps`); validation and test frames are real, so every choice is made on "
            "the target's own validation frames. ± is the std over GROWL training seeds (per seed: mean over folds); "
            "the baselines' rows for the same settings are in the grouping and GROWL sections (GCFF and REFORM have "
            "nothing to learn from extra frames: they tune on validation frames only).",
            "",
            f"Generated with SYNTH_SEEDS={seeds}"
            + (f" SYNTH_SETTINGS={wanted}" if wanted else "")
            + " (benchmarks/results_synthetic.py).",
            "",
            f"| setting | GROWL {config} trained on | F1 @2/3 | F1 @1 | seeds |",
            "| --- | --- | --- | --- | --- |",
            *rows,
            "",
            *cmds,
        ]
    )
