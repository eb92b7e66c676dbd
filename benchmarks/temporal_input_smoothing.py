"""Study: smoothing each tracked person's inputs over time before GROWL, beside the switching filter.

The temporal mode (``services/grouper/temporal``) filters GROWL's *outputs*, the link probabilities.
This study asks whether filtering its *inputs* as well helps: before the network sees a frame, each
person's position and facing direction are replaced by causal exponential averages over the
stream (``smooth_stream``: facing averaged as a unit vector; a person new to the stream starts
from its own measurement). Candidates, all chosen per split on the validation streams alone by
Setti F1 at T=2/3 (ties to the smaller factors), test streams then run in time order:

- ``single``: the single-frame method;
- ``switching``: today's temporal mode (the switching filter's memory from its grid);
- ``smoothing``: inputs smoothed (position x facing factors from the grids below), no filter;
- ``joint``: both, chosen together over the product of the grids;
- ``facing only``: facing smoothed, positions as measured, no filter. This rule was added after
  the first three had been seen on the test frames (position smoothing lowered them), so its
  figures are not a clean test of a rule fixed in advance.

Same protocols, settings and training (GROWL ``best``, seed 0, one model per split) as the
``temporal-grouping`` section, so ``single`` and ``switching`` reproduce its rows. Fitted models
are cached under ``--cache`` so a rerun only re-scores.

    python -m benchmarks.temporal_input_smoothing --cache /tmp/growl-smoothing-models
    GROWL_SMOOTHING_CACHE=/tmp/growl-smoothing-models python -m benchmarks.make_results --section temporal-input-smoothing
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.results_common import command_line, frames
from benchmarks.results_temporal import CP_DANTE, SETTINGS, setting_name
from common.group_metric import TWO_THIRDS, score_frames
from common.scene import Frame
from services.grouper.estimator import GroupEstimator
from services.grouper.evaluation import _train_positions
from services.grouper.growl import checkpoint
from services.grouper.methods import make_method
from services.grouper.protocols import make_splits
from services.grouper.temporal.frame_scores import FrameScorer
from services.grouper.temporal.selection import SWITCHING_MEMORY_GRID, run_streams, stream_scores
from services.grouper.temporal.stream import SWITCHING
from services.grouper.temporal.streams import split_streams
from services.orientation.tracking.orientation_smoothing import angles, unit_vectors

POSITION_MEMORIES = (0.0, 0.5, 0.8)
FACING_MEMORIES = (0.0, 0.3, 0.5, 0.7, 0.8, 0.9)
MAKE = "python -m benchmarks.make_results --section temporal-input-smoothing"
Candidate = tuple[float, float, float]  # (position memory, facing memory, switching filter memory)


def smooth_stream(stream: Iterable[Frame], position_memory: float, facing_memory: float) -> list[Frame]:
    """The frames of one stream with each person's position and facing replaced by causal
    exponential averages (``memory * past + (1 - memory) * now``; facing as a unit vector)."""
    past: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    out = []
    for frame in stream:
        xy, facing = frame.positions(), unit_vectors(frame.orientations())
        for row, pid in enumerate(frame.ids):
            if pid in past:
                xy[row] = position_memory * past[pid][0] + (1.0 - position_memory) * xy[row]
                facing[row] = facing_memory * past[pid][1] + (1.0 - facing_memory) * facing[row]
        past = {pid: (xy[row], facing[row]) for row, pid in enumerate(frame.ids)}
        people = (replace(p, x=float(x), y=float(y), theta=float(t)) for p, (x, y), t in zip(frame.people, xy, angles(facing)))
        out.append(replace(frame, people=tuple(people)))
    return out


def candidate_scores(estimator: GroupEstimator, streams: Sequence[Sequence[Frame]]) -> dict[Candidate, tuple[float, float]]:
    """Setti F1 at T=2/3 and T=1 of every candidate on ``streams`` (each from a fresh filter)."""
    truths = [f.groups for s in streams for f in s]
    scorer = FrameScorer(estimator)
    out: dict[Candidate, tuple[float, float]] = {}
    for a_pos in POSITION_MEMORIES:
        for a_face in FACING_MEMORIES:
            smoothed = [smooth_stream(s, a_pos, a_face) for s in streams]
            scores = stream_scores(scorer, smoothed)
            for memory in SWITCHING_MEMORY_GRID:
                predictions = run_streams(estimator, smoothed, memory, scores, SWITCHING)
                out[(a_pos, a_face, memory)] = (
                    score_frames(truths, predictions, TWO_THIRDS).f1,
                    score_frames(truths, predictions, 1.0).f1,
                )
    return out


RULES: dict[str, list[Candidate]] = {
    "single": [(0.0, 0.0, 0.0)],
    "switching": [(0.0, 0.0, m) for m in SWITCHING_MEMORY_GRID],
    "smoothing": [(p, f, 0.0) for p in POSITION_MEMORIES for f in FACING_MEMORIES],
    "joint": [(p, f, m) for p in POSITION_MEMORIES for f in FACING_MEMORIES for m in SWITCHING_MEMORY_GRID],
    "facing only (chosen after seeing test)": [(0.0, f, 0.0) for f in FACING_MEMORIES],
}


def choose(validation: dict[Candidate, tuple[float, float]], candidates: Sequence[Candidate]) -> Candidate:
    """The candidate with the best validation F1 at T=2/3; ties to the smaller factors."""
    return max(sorted(candidates, key=sum), key=lambda c: round(validation[c][0], 9))


def fitted(split_name: str, k: int, split: Any, cache: Path | None) -> GroupEstimator:
    """GROWL best, seed 0, fitted on the split (loaded from ``cache`` when it holds the model)."""
    path = cache / f"{split_name}_{k}.pt" if cache is not None else None
    if path is not None and path.exists():
        return make_method("growl", model=str(path))
    est: Any = make_method("growl", config="best", seed=0)
    est.fit(split.train, split.validation or None)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        checkpoint.save(str(path), est.network_, est.growl_config_, est.threshold_)
        # scored as loaded, so a first run and a rerun from the cache score the very same estimator
        return make_method("growl", model=str(path))
    return est


def study_setting(data: str, protocol: str, train: Sequence[str], cache: Path | None) -> dict[str, Any]:
    test_frames = frames(data)
    train_frames = [f for name in train for f in frames(name)] or None
    positions = _train_positions({id(f): i for i, f in enumerate(test_frames)}, train_frames)
    key = "_".join([data, protocol, *train])
    runs: list[dict[str, Any]] = []
    tests: list[dict[Candidate, tuple[float, float]]] = []
    for k, split in enumerate(make_splits(protocol, test_frames, train_frames)):
        t0 = time.perf_counter()
        est = fitted(key, k, split, cache)
        val = candidate_scores(est, split_streams(split.validation, positions))
        tests.append(candidate_scores(est, split_streams(split.test, positions)))
        picks = {rule: choose(val, cands) for rule, cands in RULES.items()}
        runs.append({rule: {"chosen": list(c), "test": list(tests[-1][c]), "validation": val[c][0]} for rule, c in picks.items()})
        print(f"{key} split {k}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    return {
        "setting": setting_name(data, protocol, train),
        "runs": runs,
        "mean": {rule: [float(np.mean([r[rule]["test"][t] for r in runs])) for t in (0, 1)] for rule in RULES},
        "ceiling": ceilings(tests),
    }


def ceilings(tests: Sequence[dict[Candidate, tuple[float, float]]]) -> dict[str, list[float]]:
    """Per rule, the one candidate (the same on every split) with the best mean *test* F1 at T=2/3
    over the splits' ``candidate_scores``, as (its factors..., F1 @2/3, F1 @1): what the rule could
    reach with a perfect choice, for insight only (a choice on test frames is no method)."""
    out = {}
    for rule in ("switching", "smoothing", "joint"):
        mean = {c: np.mean([t[c] for t in tests], axis=0) for c in RULES[rule]}
        best = max(sorted(RULES[rule], key=sum), key=lambda c: round(float(mean[c][0]), 9))
        out[rule] = [*best, *mean[best].tolist()]
    return out


def smoothing_data() -> dict[str, Any]:
    """The study on every setting (GROWL_SMOOTHING_CACHE: the model folder; without it every model is
    trained first, as the temporal-grouping section trains them)."""
    cache = os.environ.get("GROWL_SMOOTHING_CACHE")
    t0 = time.perf_counter()
    results = [study_setting(*setting, cache=Path(cache) if cache else None) for setting in SETTINGS]
    return {"rules": list(RULES), "settings": results, "seconds": time.perf_counter() - t0}


def losses(data: dict[str, Any], rule: str) -> list[str]:
    """Where ``rule``'s mean test F1 is below the single-frame method's: ``setting @T``."""
    out = []
    for r in data["settings"]:
        for t, name in ((0, "2/3"), (1, "1")):
            if r["mean"][rule][t] < r["mean"]["single"][t] - 1e-12:
                out.append(f"{r['setting']} @{name}")
    return out


def _factors(c: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in c) + ")"


def conclusions(data: dict[str, Any]) -> list[str]:
    """What the table says about the issue's targets, worded from the figures."""
    rules = data["rules"][1:]
    clean = [q for q in rules if not losses(data, q)]
    out = [
        f"Rules without a loss to the single frame: {', '.join(f'`{q}`' for q in clean)}."
        if clean
        else "No rule avoids every loss to the single frame."
    ]
    by_setting = {r["setting"]: r for r in data["settings"]}
    worst = min(
        (
            (r["mean"]["joint"][t] - r["mean"]["single"][t], r["setting"], name, t)
            for r in data["settings"]
            for t, name in ((0, "2/3"), (1, "1"))
        ),
        default=None,
    )
    if worst is not None and worst[0] < 0:
        r = by_setting[worst[1]]
        out.append(
            f"The largest loss of `joint`, which chooses among all candidates: {worst[1]} at T={worst[2]}, "
            f"{r['mean']['joint'][worst[3]]:.3f} against {r['mean']['single'][worst[3]]:.3f}."
        )
    cp = by_setting.get("cocktail_party (folds5)")
    if cp is not None:
        best = max(cp["ceiling"].values(), key=lambda c: c[3])
        out.append(
            f"On Cocktail Party folds5 even the best fixed candidate chosen on test reaches {best[3]:.3f} at T=2/3, "
            f"{'above' if best[3] > CP_DANTE else 'short of'} DANTE's {CP_DANTE}: smoothing over time, of inputs or outputs, "
            "does not close that gap with these models."
        )
    out.append("The temporal mode keeps the switching filter alone.")
    return out


def mean_table(settings: Sequence[dict[str, Any]], rules: Sequence[str]) -> list[str]:
    """Markdown lines: per setting, each rule's mean test F1 at T=2/3 / T=1."""
    lines = ["| setting | " + " | ".join(rules) + " |", "| --- " * (len(rules) + 1) + "|"]
    for r in settings:
        lines.append(f"| {r['setting']} | " + " | ".join(f"{r['mean'][q][0]:.3f} / {r['mean'][q][1]:.3f}" for q in rules) + " |")
    return lines


def smoothing_section(data: dict[str, Any]) -> str:
    rules = data["rules"]
    lines = [
        "## Temporal grouping: smoothing GROWL's inputs over time (study, not adopted)",
        "",
        "Whether causal smoothing of each person's position and facing before GROWL helps, alone or",
        "with the switching filter of its outputs (`benchmarks/temporal_input_smoothing.py`: exponential",
        f"averages per person id, position factors {', '.join(f'{a:g}' for a in POSITION_MEMORIES)}, facing",
        f"factors {', '.join(f'{a:g}' for a in FACING_MEMORIES)}, facing averaged as a unit vector). Each rule",
        "chooses its factors per split on the validation streams by Setti F1 at T=2/3; the test streams",
        "then run in time order. Same settings, protocols and models (GROWL best, seed 0, one per split)",
        "as the temporal-grouping section, so its `single` and `switching` columns reproduce that table.",
        "`facing only` was added after the other rules had been seen on the test frames, so it is not a",
        "clean test of a rule fixed in advance.",
        "",
        *mean_table(data["settings"], rules),
    ]
    lines += ["", "Setti F1 at T=2/3 / T=1 on the test frames, mean over splits. Where each rule loses to the single frame:", ""]
    for q in rules[1:]:
        lost = losses(data, q)
        lines.append(f"- `{q}`: {len(lost)} of {2 * len(data['settings'])}" + (f" ({'; '.join(lost)})" if lost else ""))
    lines += ["", "Factors chosen per split (position, facing, switching memory):", ""]
    for r in data["settings"]:
        chosen = "; ".join(f"`{q}` " + ", ".join(_factors(run[q]["chosen"]) for run in r["runs"]) for q in rules[1:])
        lines.append(f"- {r['setting']}: {chosen}")
    lines += [
        "",
        "What a perfect choice could reach, for insight only: per rule the one candidate (the same on",
        "every split) with the best mean test F1 at T=2/3 (a choice on test frames is no method):",
        "",
        "| setting | " + " | ".join(f"{q}: best fixed candidate" for q in ("switching", "smoothing", "joint")) + " |",
        "| --- | --- | --- | --- |",
    ]
    for r in data["settings"]:
        cells = [
            f"{c[3]:.3f} / {c[4]:.3f} at ({c[0]:g}, {c[1]:g}, {c[2]:g})"
            for c in (r["ceiling"][q] for q in ("switching", "smoothing", "joint"))
        ]
        lines.append(f"| {r['setting']} | " + " | ".join(cells) + " |")
    lines += ["", *conclusions(data), ""]
    lines += [
        command_line(f"GROWL_SMOOTHING_CACHE=/tmp/growl-smoothing-models {MAKE}", data["seconds"]),
    ]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=None, help="folder for fitted models (reused when present)")
    ap.add_argument("--settings", type=int, nargs="*", default=None, help="indices into results_temporal.SETTINGS")
    ap.add_argument("--json", type=Path, default=None, help="write every run's choices and scores here")
    args = ap.parse_args(argv)
    chosen = range(len(SETTINGS)) if args.settings is None else args.settings
    results = [study_setting(*SETTINGS[i], cache=args.cache) for i in chosen]
    print("\n".join(mean_table(results, list(RULES))))
    print("(Setti F1 at T=2/3 / T=1 on the test frames, mean over splits)")
    for r in results:
        print(r["setting"], {rule: [tuple(run[rule]["chosen"]) for run in r["runs"]] for rule in RULES})
        print("   ceiling (one candidate for all splits, chosen on test):", r["ceiling"])
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
