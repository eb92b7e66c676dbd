"""The ``growl-variants`` section of docs/RESULTS.md: candidate changes to ``best`` over training seeds.

    python -m benchmarks.make_results --section growl-variants

Each configuration of ``growl.config.VARIANTS`` runs the seed study of the ``growl-seeds`` section (the
same settings, protocols and seeds); its rows stand beside ``best``'s rows of that section, read from
its cache (benchmarks/results/growl_seeds.json), so both come from the same splits and seeds. On the
cross-dataset transfer settings (train on both SALSA sessions, test on another dataset) ``best`` and
every candidate run here.

Each evaluation's per-seed scores are kept in benchmarks/results/growl_variants.json, keyed by the
configuration's fields that differ from the defaults, the setting and the seed count: adding a candidate runs only that
candidate, and changing a configuration reruns it.

Environment knobs: GROWL_SEEDS [5] training seeds, VARIANT_WORKERS [2] evaluations at once (one core each).
"""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Callable

import numpy as np

from benchmarks.results_grouping import SETTINGS, command
from benchmarks.results_growl import ROOT, SEEDS, SEEDS_CACHE, TRANSFER_TARGETS, _setting, frames, mean_std_cell, per_seed_means
from services.grouper.evaluation import evaluate
from services.grouper.growl.config import CONFIGS, VARIANTS, GrowlConfig

WORKERS = int(os.environ.get("VARIANT_WORKERS", "2"))


SALSA = ("salsa_ps", "salsa_cpp")
CACHE = ROOT / "benchmarks" / "results" / "growl_variants.json"


def _cache_key(name: str, data: str, protocol: str, train: tuple[str, ...]) -> str:
    """The configuration's fields that differ from ``GrowlConfig()`` (so adding a field with a
    neutral default keeps every stored evaluation), the setting and the seed count."""
    config = CONFIGS[name].to_dict()
    default = GrowlConfig().to_dict()
    changed = {k: v for k, v in config.items() if v != default[k]}
    return json.dumps([changed, data, protocol, list(train), SEEDS], sort_keys=True)


def _run(name: str, data: str, protocol: str, train: tuple[str, ...]) -> tuple[list[float], list[float], float]:
    t0 = time.perf_counter()
    train_frames = [f for t in train for f in frames(t)] or None
    res = evaluate("growl", frames(data), protocol, {"config": name}, train_frames, SEEDS)
    return per_seed_means(res, "T=2/3"), per_seed_means(res, "T=1"), time.perf_counter() - t0


def _best_cells(row: str) -> tuple[str, str]:
    """``best``'s F1 cells at 2/3 and 1 from a growl-seeds row ``| setting | f23 | f1 | ...``."""
    cells = [c.strip() for c in row.strip().strip("|").split("|")]
    return cells[1], cells[2]


def variants_section(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> str:
    cache = json.loads(SEEDS_CACHE.read_text(encoding="utf-8")) if SEEDS_CACHE.is_file() else {}
    seed_jobs = [(name, data, protocol, (train,) if train else ()) for name in VARIANTS for data, protocol, train, _ in SETTINGS]
    transfer_jobs = [(name, target, "cross", SALSA) for target in TRANSFER_TARGETS for name in ("best", *VARIANTS)]
    jobs = seed_jobs + transfer_jobs
    stored = json.loads(CACHE.read_text(encoding="utf-8")) if CACHE.is_file() else {}
    todo = [job for job in jobs if _cache_key(*job) not in stored]
    if todo:
        with ProcessPoolExecutor(max_workers=max(1, WORKERS)) as pool:
            for job, result in zip(todo, pool.map(_run, *zip(*todo))):
                stored[_cache_key(*job)] = list(result)
                CACHE.parent.mkdir(parents=True, exist_ok=True)
                CACHE.write_text(json.dumps(stored, indent=1) + "\n", encoding="utf-8")
    results = [tuple(stored[_cache_key(*job)]) for job in jobs]
    rows, transfer_rows, cmds = [], [], []
    for (name, data, protocol, train), (f23, f1, seconds) in zip(jobs, results):
        per = ", ".join(f"{a:.3f}" for a in f23)
        label = VARIANTS[name][0] + f" (`{name}`)" if name in VARIANTS else "best"
        if protocol == "cross" and train == SALSA:
            transfer_rows.append(f"| SALSA (ps + cpp) -> {data} | {label} | {mean_std_cell(f23)} | {mean_std_cell(f1)} | {per} |")
            cmds.append(f"    {command('growl', {'config': name}, SEEDS, data, protocol, train, 'head')}   # {seconds:.0f} s")
            log(f"variant {name} SALSA -> {data}: {np.mean(f23):.3f} / {np.mean(f1):.3f}")
            continue
        setting = _setting(data, protocol, train[0] if train else None)
        best23, best1 = _best_cells(cache[setting]["row"]) if setting in cache else ("-", "-")
        rows.append(f"| {setting} | {label} | {mean_std_cell(f23)} | {mean_std_cell(f1)} | {per} | {best23} | {best1} |")
        cmds.append(f"    {command('growl', {'config': name}, SEEDS, data, protocol, train, 'head')}   # {seconds:.0f} s")
        log(f"variant {name} {setting}: {np.mean(f23):.3f} / {np.mean(f1):.3f}")
    return "\n".join(
        [
            "## Candidate changes to GROWL best, over training seeds",
            "",
            f"Each candidate over {SEEDS} training seeds on the seed study's settings: per seed the protocol's mean F1 "
            "(over folds), then mean ± std over seeds. The `best` columns are the growl-seeds section's rows "
            "(same splits, same seeds). A candidate joins `best` only with every section that reports `best` "
            "regenerated and the bundled model retrained.",
            "",
            f"Generated with GROWL_SEEDS={SEEDS} (benchmarks/results_variants.py).",
            "",
            "| setting | configuration | F1 @2/3 | F1 @1 | per seed @2/3 | best @2/3 | best @1 |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            *rows,
            "",
            "Cross-dataset transfer, `best` and each candidate over the same seeds:",
            "",
            "| setting | configuration | F1 @2/3 | F1 @1 | per seed @2/3 |",
            "| --- | --- | --- | --- | --- |",
            *transfer_rows,
            "",
            *cmds,
        ]
    )
