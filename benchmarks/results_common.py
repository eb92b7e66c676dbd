"""What the results builders and renderers share: the data sets, the seed count, per-seed scores and
how a mean ± std is kept in a section's JSON and written in its markdown.

Both ``benchmarks.growl_seed_runs`` (the run store) and the section modules import from here, so the
store no longer imports a section module that imports the store back.

A score over several runs is kept as a *stat*: ``{"mean": m, "std": s}`` (``std`` is ``None`` for a
single run, which the markdown shows as the mean alone), optionally with ``"values"``, the per-seed
figures it summarises.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Sequence
from typing import Any

import numpy as np

from common.paths import dataset_file
from common.scene import Frame
from common.scene_io import read_frames

SEEDS = int(os.environ.get("GROWL_SEEDS", "5"))

Stat = dict[str, Any]

_cache: dict[str, list[Frame]] = {}


def frames(name: str) -> list[Frame]:
    """The frames of shared dataset ``name`` (read once per process)."""
    if name not in _cache:
        _cache[name] = read_frames(dataset_file(name))
    return _cache[name]


def per_seed_means(result: dict[str, Any], key: str) -> list[float]:
    """The protocol's F1 at ``key`` per training seed (mean over folds), seeds in order."""
    by_seed: dict[int, list[float]] = {}
    for run in result["runs"]:
        by_seed.setdefault(int(run.get("seed", 0)), []).append(run["scores"][key]["f1"])
    return [float(np.mean(v)) for _, v in sorted(by_seed.items())]


def stat_of(values: Sequence[float], keep_values: bool = False) -> Stat:
    """Mean and sample std (ddof = 1; ``None`` for one value) of ``values``, as kept in a section's JSON."""
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        raise ValueError("stat_of: no values to summarise")
    out: Stat = {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if a.size > 1 else None}
    if keep_values:
        out["values"] = [float(v) for v in a]
    return out


def cell(stat: Stat) -> str:
    """``0.812 ± 0.020``, or ``0.812`` when the stat has no std (a single run)."""
    if stat.get("std") is None:
        return f"{stat['mean']:.3f}"
    return f"{stat['mean']:.3f} ± {stat['std']:.3f}"


def values_cell(stat: Stat) -> str:
    """The per-seed figures of ``stat``, three decimals, comma-separated."""
    return ", ".join(f"{v:.3f}" for v in stat["values"])


def mean_std_cell(values: Sequence[float]) -> str:
    """``cell(stat_of(values))``: the markdown of a list of per-seed figures."""
    return cell(stat_of(values))


def setting_label(data: str, protocol: str, train: str | None) -> str:
    """How a setting is named in every table: ``salsa_cpp (cross, trained on salsa_ps)``."""
    return f"{data} ({protocol}{', trained on ' + train if train else ''})"


def command_line(command: str, seconds: float | None = None, note: str | None = None) -> str:
    """One indented reproduce line of a section, with the time it took (``# 12 s``) or a note."""
    if seconds is not None:
        return f"    {command}   # {seconds:.0f} s"
    if note:
        return f"    {command}   # {note}"
    return f"    {command}"


def machine(**extra: Any) -> dict[str, Any]:
    """The machine a benchmark ran on (CPUs, processor, Python) and ``extra`` entries, for its JSON."""
    return {
        "cpus": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        **extra,
    }
