"""GROWL seed studies, each evaluation run once and stored: the ``growl-seeds``, ``growl`` (transfer)
and ``growl-variants`` sections of docs/RESULTS.md all read their GROWL rows from here.

A run is one ``evaluate`` of a named configuration over ``SEEDS`` training seeds on one setting; its
per-seed F1 at T=2/3 and T=1 (mean over folds) and its wall time are kept in
benchmarks/results/growl_seed_runs.json, keyed by the configuration's fields that differ from
``GrowlConfig()``, the setting and the seed count. So a configuration reached under two names (``best``
and a candidate it adopted) is one run, adding a field with a neutral default keeps every stored run,
and changing a configuration runs it again.

Environment knobs: GROWL_SEEDS [5] training seeds, VARIANT_WORKERS [2] evaluations at once (one core each).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from benchmarks.results_common import SEEDS, frames, per_seed_means
from services.grouper.evaluation import evaluate
from services.grouper.growl.config import GrowlConfig, get_config

WORKERS = int(os.environ.get("VARIANT_WORKERS", "2"))
# the store sits beside this module (the benchmarks run from a checkout, never from an installed package)
STORE = Path(__file__).resolve().parent / "results" / "growl_seed_runs.json"

# (configuration name, test data, protocol, training data names)
Job = tuple[str, str, str, tuple[str, ...]]
# (per-seed F1 @2/3, per-seed F1 @1, seconds)
Run = tuple[list[float], list[float], float]


def run_key(name: str, data: str, protocol: str, train: Sequence[str]) -> str:
    config = get_config(name).to_dict()
    default = GrowlConfig().to_dict()
    changed = {k: v for k, v in config.items() if v != default[k]}
    return json.dumps([changed, data, protocol, list(train), SEEDS], sort_keys=True)


def _evaluate(name: str, data: str, protocol: str, train: tuple[str, ...]) -> Run:
    t0 = time.perf_counter()
    train_frames = [f for t in train for f in frames(t)] or None
    res = evaluate("growl", frames(data), protocol, {"config": name}, train_frames, SEEDS)
    return per_seed_means(res, "T=2/3"), per_seed_means(res, "T=1"), time.perf_counter() - t0


def missing_runs(jobs: Sequence[Job]) -> list[Job]:
    """The jobs the store does not hold yet (what ``seed_runs`` would train), without training any."""
    stored = json.loads(STORE.read_text(encoding="utf-8")) if STORE.is_file() else {}
    return [job for job in jobs if run_key(*job) not in stored]


def seed_runs(jobs: Sequence[Job]) -> list[Run]:
    """Each job's run, evaluating (``WORKERS`` at a time) only those not stored yet; the store is
    written after every finished run, so an interrupted study resumes where it stopped."""
    stored = json.loads(STORE.read_text(encoding="utf-8")) if STORE.is_file() else {}
    todo = list({run_key(*job): job for job in jobs if run_key(*job) not in stored}.values())
    if todo:
        with ProcessPoolExecutor(max_workers=max(1, WORKERS)) as pool:
            for job, result in zip(todo, pool.map(_evaluate, *zip(*todo))):
                stored[run_key(*job)] = list(result)
                STORE.parent.mkdir(parents=True, exist_ok=True)
                STORE.write_text(json.dumps(stored, indent=1) + "\n", encoding="utf-8")
    return [tuple(stored[run_key(*job)]) for job in jobs]
