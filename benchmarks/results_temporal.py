"""The ``temporal-grouping`` section of docs/RESULTS.md: grouping that uses the past, beside single frames.

``temporal_data`` runs ``evaluate(..., temporal=True)`` for GROWL ``best`` and GCFF on every setting of
the grouping table: each fitted model is scored per frame (the single-frame method) and in the causal
temporal mode (``services/grouper/temporal``: its filter factor chosen on the split's validation
streams, each test stream processed in time order), so both figures of a row pair come from the same
trained model in the same run. ``temporal_section`` renders the table and the issue's targets.

    python -m benchmarks.results_temporal          # fill the run store (one evaluation at a time)
    python -m benchmarks.make_results --section temporal-grouping
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from benchmarks.results_common import cell, command_line, frames
from benchmarks.results_grouping import command
from common.paired_bootstrap import BLOCK_FRAMES, RESAMPLES
from services.grouper.evaluation import evaluate

# (test data, protocol, training data for 'cross'); Cocktail Party first: the target.
SETTINGS: list[tuple[str, str, tuple[str, ...]]] = [
    ("cocktail_party", "folds5", ()),
    ("salsa_ps", "temporal", ()),
    ("salsa_cpp", "cross", ("salsa_ps",)),
    ("coffeebreak", "folds5", ()),
    ("cocktail_party", "cross", ("salsa_ps", "salsa_cpp")),
    ("coffeebreak", "cross", ("salsa_ps", "salsa_cpp")),
]
METHODS: list[tuple[str, str]] = [("GROWL best", "growl"), ("GCFF", "gcff")]
SEEDS = 1  # GROWL training seeds per split (one: ~110 s per split on one shared core)
# The Cocktail Party figures: today's single-frame best (5 seeds), DANTE's single-frame, the goal.
CP_TODAY, CP_DANTE, CP_GOAL = 0.832, 0.883, 0.90
# Run store: one evaluation per (setting, method), written as each finishes (see fill_store).
STORE = Path(__file__).resolve().parent / "results" / "temporal_runs.json"


def setting_name(data: str, protocol: str, train: Sequence[str]) -> str:
    if not train:
        return f"{data} ({protocol})"
    source = "SALSA (ps + cpp)" if len(train) > 1 else train[0]
    return f"{data} ({protocol}, trained on {source})"


def _scores(summary: dict[str, Any], runs: int) -> dict[str, Any]:
    def st(s: dict[str, float]) -> dict[str, Any]:
        return {"mean": float(s["mean"]), "std": None if runs == 1 else float(s["std"])}

    return {t: {k: st(summary[t][k]) for k in ("precision", "recall", "f1")} for t in ("T=2/3", "T=1")}


# Bumped when what a run stores changes (2: GROWL's switching filter, with the exponential one beside it;
# 3: the paired bootstrap interval of temporal minus single-frame F1).
STORE_VERSION = 3


def run_key(data: str, protocol: str, train: Sequence[str], method: str) -> str:
    return json.dumps([data, protocol, list(train), method, SEEDS, STORE_VERSION])


def row_of(result: dict[str, Any], data: str, protocol: str, train: Sequence[str], label: str, seconds: float) -> dict[str, Any]:
    """One table row from an ``evaluate(..., temporal=True)`` result (or ``evaluate --temporal --json``)."""
    n = result["summary"]["runs"]
    method = result["method"]
    return {
        "setting": setting_name(data, protocol, train),
        "method": label,
        "runs": n,
        "single": _scores(result["summary"], n),
        "temporal": _scores(result["temporal_summary"], n),
        "memories": [r["temporal"]["memory"] for r in result["runs"]],
        "filtered": result["runs"][0]["temporal"]["filtered"],
        "filter": result["runs"][0]["temporal"]["filter"],
        "alternatives": {
            kind: {
                "scores": _scores(summary, n),
                "memories": [r["temporal"]["alternatives"][kind]["memory"] for r in result["runs"]],
            }
            for kind, summary in result.get("temporal_alternatives_summary", {}).items()
        },
        "per_run_f1_23": [[r["scores"]["T=2/3"]["f1"], r["temporal"]["scores"]["T=2/3"]["f1"]] for r in result["runs"]],
        "difference": result["temporal_difference"],
        "command": command(method, {}, SEEDS if method == "growl" else None, data, protocol, train, "head") + " --temporal",
        "seconds": seconds,
    }


def _store() -> dict[str, Any]:
    return json.loads(STORE.read_text(encoding="utf-8")) if STORE.is_file() else {}


def jobs() -> list[tuple[tuple[str, str, tuple[str, ...]], tuple[str, str]]]:
    """Every (setting, method): GCFF first (seconds), then GROWL, its five-split CoffeeBreak last."""
    out = [(setting, m) for m in METHODS[::-1] for setting in SETTINGS]
    out.sort(key=lambda job: job[1][1] == "growl" and job[0][1] == "folds5" and job[0][0] != "cocktail_party")
    return out


@contextmanager
def _locked_store() -> Iterator[None]:
    """Hold an exclusive lock on the store's lock file (two ``--jobs`` processes share the store)."""
    STORE.parent.mkdir(parents=True, exist_ok=True)
    with open(STORE.with_suffix(".lock"), "w", encoding="utf-8") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def fill_store(log: Any = print, only: Sequence[int] | None = None) -> None:
    """Run every (setting, method) not in the store yet (``only``: those indices of ``jobs()``), one
    at a time, writing the store after each (an interrupted study resumes where it stopped)."""
    for index, ((data, protocol, train), (label, method)) in enumerate(jobs()):
        key = run_key(data, protocol, train, method)
        if (only is not None and index not in only) or key in _store():
            continue
        train_frames = [f for name in train for f in frames(name)] or None
        t0 = time.perf_counter()
        result = evaluate(method, frames(data), protocol, {}, train_frames, SEEDS, temporal=True)
        row = row_of(result, data, protocol, train, label, time.perf_counter() - t0)
        with _locked_store():
            stored = _store()
            stored[key] = row
            STORE.write_text(json.dumps(stored, indent=1) + "\n", encoding="utf-8")
        log(
            f"{row['setting']} {label}: single {row['single']['T=2/3']['f1']['mean']:.3f} "
            f"temporal {row['temporal']['T=2/3']['f1']['mean']:.3f} memories {row['memories']} ({row['seconds']:.0f} s)"
        )


def temporal_data() -> dict[str, Any]:
    """Every (setting, method) pair, single-frame and temporal, from one ``evaluate`` call each (about
    25 min of one free core, nearly all GROWL training), through the run store. With
    TEMPORAL_STORED_ONLY=1 nothing is run: the rows stored so far, the rest listed as not measured."""
    if os.environ.get("TEMPORAL_STORED_ONLY") != "1":
        fill_store(lambda msg: print(msg, file=sys.stderr, flush=True))
    stored = _store()
    rows, missing = [], []
    for data, protocol, train in SETTINGS:
        for label, method in METHODS:
            key = run_key(data, protocol, train, method)
            if key in stored:
                rows.append(stored[key])
            else:
                missing.append(f"{setting_name(data, protocol, train)} {label}")
    return {"seeds": SEEDS, "rows": rows, "missing": missing}


def _targets(rows: list[dict[str, Any]]) -> list[str]:
    growl = [r for r in rows if r["method"] == "GROWL best"]
    cp = next((r for r in growl if r["setting"] == "cocktail_party (folds5)"), None)
    out = []
    if cp:
        single, temporal = cp["single"]["T=2/3"]["f1"]["mean"], cp["temporal"]["T=2/3"]["f1"]["mean"]
        met = "met" if temporal > single else "not met"
        out.append(
            f"- Temporal beats single-frame `best` on Cocktail Party folds5 (same models): {temporal:.3f} against "
            f"{single:.3f}: **{met}**. Against the figures of the issue: today's {CP_TODAY} (5 seeds) "
            f"{'passed' if temporal > CP_TODAY else 'not passed'}, DANTE's {CP_DANTE} "
            f"{'passed' if temporal > CP_DANTE else 'not passed'}, the goal {CP_GOAL} "
            f"{'reached' if temporal >= CP_GOAL else 'not reached'}."
        )
    losses = []
    for r in growl:
        if r is cp:
            continue
        for t in ("T=2/3", "T=1"):
            a, b = r["single"][t]["f1"]["mean"], r["temporal"][t]["f1"]["mean"]
            if b < a - 1e-9:
                losses.append(f"{r['setting']} at {t} ({b:.3f} against {a:.3f}{_interval(r, t)})")
    out.append(
        "- Temporal does not lose on any other setting (GROWL best, F1 at T=2/3 and T=1): "
        + ("**met**." if not losses else "**not met**: loses on " + "; ".join(losses) + ".")
    )
    return out


def _interval(r: dict[str, Any], t: str) -> str:
    d = r.get("difference", {}).get(t)
    return "" if d is None else f"; difference {d['difference']:+.3f}, 95 % interval {d['low']:+.3f} to {d['high']:+.3f}"


def _difference_rows(rows: list[dict[str, Any]]) -> list[str]:
    out = []
    for r in rows:
        if "difference" not in r:
            continue
        cells = []
        for t in ("T=2/3", "T=1"):
            d = r["difference"][t]
            sure = "gain" if d["low"] > 0 else "loss" if d["high"] < 0 else "not sure"
            cells.append(f"{d['difference']:+.3f} ({d['low']:+.3f} to {d['high']:+.3f}) | {sure}")
        out.append(f"| {r['setting']} | {r['method']} | " + " | ".join(cells) + " |")
    return out


def _modes(r: dict[str, Any]) -> list[tuple[str, dict[str, Any], str]]:
    """(mode label, scores, memories cell) of a row: single frame, the default filter, the others."""
    filt = r.get("filter", "exponential")
    out = [("single frame", r["single"], ""), (f"temporal, {filt}", r["temporal"], ", ".join(f"{m:g}" for m in r["memories"]))]
    for kind, alt in r.get("alternatives", {}).items():
        out.append((f"temporal, {kind}", alt["scores"], ", ".join(f"{m:g}" for m in alt["memories"])))
    return out


def temporal_section(data: dict[str, Any]) -> str:
    rows, commands = [], []
    for r in data["rows"]:
        for label, s, memo in _modes(r):
            cells = [cell(s[t][k]) for t in ("T=2/3", "T=1") for k in ("precision", "recall", "f1")]
            rows.append(f"| {r['setting']} | {r['method']} | {label} | " + " | ".join(cells) + f" | {memo} | {r['runs']} |")
        commands.append(command_line(r["command"], r["seconds"]))
    return "\n".join(
        [
            "## Temporal grouping (causal, same models)",
            "",
            "Grouping that uses the past (services/grouper/temporal): per pair of tracked ids, a filtered score,",
            "restarted for a person new to the stream; groups are cut from the filtered scores by the method's own",
            "step. GROWL's link probabilities go through a switching-state filter (`switching_filter.py`: each",
            "pair is together or apart and switches between frames with probability (1 - memory) / 2; a frame's",
            "probability is evidence about the model's own threshold; the output is cut with that threshold and",
            "rule). GCFF, which has no probabilities, filters co-membership (1 when a frame groups the pair) with",
            "the exponential filter `memory * previous + (1 - memory) * current` and cuts by average linkage at",
            "1/2. For GROWL the exponential filter (the previous round's) is run beside it on the same model:",
            "`temporal, exponential`. `memory` per frame is chosen per split and per filter on the validation",
            "frames alone, processed as streams in time order (one stream per sequence and contiguous run of the",
            "file; candidates 0 to 0.98 for the switching filter, 0 to 0.9 for the exponential one, 0 being the",
            "single-frame method, ties to the smaller), by Setti F1 at T=2/3; each test block is then processed",
            "as one stream per sequence, in time order, from a fresh filter. Protocols as in the grouping",
            "table. All figures of a setting and method come from the same fitted model in the same run;",
            f"GROWL is trained with {data['seeds']} seed per split (± is the std over folds, ddof = 1).",
            "",
            "The switching filter came after the exponential one had lost from SALSA to Cocktail Party (0.772",
            "against 0.796 at T=2/3, 0.484 against 0.599 at T=1): a long memory chosen on SALSA's slowly",
            "changing groups held Cocktail Party's pairs for frames after they had changed. Its prior is capped",
            "by the switch probability, so a frame the network is sure of flips a pair at once. That choice was",
            "made knowing the test figures of the exponential filter, so both filters stay in the table.",
            "",
            "| setting | method | mode | P @2/3 | R @2/3 | F1 @2/3 | P @1 | R @1 | F1 @1 | memory per run | runs |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *rows,
            "",
            *(["Not measured yet: " + "; ".join(data["missing"]) + ".", ""] if data.get("missing") else []),
            "How sure each difference is: temporal (the default filter) minus single-frame F1, the mean over",
            "runs as in the table, with a 95 % interval from a paired block bootstrap over the test frames",
            f"(`common/paired_bootstrap.py`: both predictions resampled together, in blocks of {BLOCK_FRAMES}",
            f"consecutive frames of a stream, each run on its own; {RESAMPLES} resamples, seed 0). `gain` / `loss`:",
            "the interval lies above / below zero. The interval covers the test frames' sampling only, not",
            "the training seed or the choice of memory on validation.",
            "",
            "| setting | method | F1 @2/3: temporal - single (95 % interval) | @2/3 "
            "| F1 @1: temporal - single (95 % interval) | @1 |",
            "| --- | --- | --- | --- | --- | --- |",
            *_difference_rows(data["rows"]),
            "",
            "Targets of issue 17 (GROWL best, its default filter):",
            "",
            *_targets(data["rows"]),
            "",
            "Reproduce with `python -m benchmarks.make_results --section temporal-grouping` (or fill the run",
            "store in two processes first: `python -m benchmarks.results_temporal --list`, then",
            "`--jobs ...` each), or one setting and method with (the time each took here on one shared core",
            "is noted):",
            "",
            *commands,
        ]
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="fill the temporal-grouping run store")
    ap.add_argument("--jobs", type=int, nargs="*", default=None, help="only these indices of jobs() (two processes: split them)")
    ap.add_argument("--list", action="store_true", help="print the jobs with their indices and stop")
    args = ap.parse_args()
    if args.list:
        for i, (setting, (label, _)) in enumerate(jobs()):
            print(i, setting_name(*setting), label)
    else:
        fill_store(only=args.jobs)
