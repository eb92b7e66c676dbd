"""The ``temporal-grouping`` section of docs/RESULTS.md: grouping that uses the past, beside single frames.

``temporal_data`` runs ``evaluate(..., temporal=True)`` for GROWL ``best`` and GCFF on every setting of
the grouping table: each fitted model is scored per frame (the single-frame method) and in the causal
temporal mode (``services/grouper/temporal``: its filter factor chosen on the split's validation
streams, each test stream processed in time order), so both figures of a row pair come from the same
trained model in the same run. ``temporal_section`` renders the table and the issue's targets.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from benchmarks.results_common import cell, command_line, frames
from benchmarks.results_grouping import command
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


def setting_name(data: str, protocol: str, train: Sequence[str]) -> str:
    if not train:
        return f"{data} ({protocol})"
    source = "SALSA (ps + cpp)" if len(train) > 1 else train[0]
    return f"{data} ({protocol}, trained on {source})"


def _scores(summary: dict[str, Any], runs: int) -> dict[str, Any]:
    def st(s: dict[str, float]) -> dict[str, Any]:
        return {"mean": float(s["mean"]), "std": None if runs == 1 else float(s["std"])}

    return {t: {k: st(summary[t][k]) for k in ("precision", "recall", "f1")} for t in ("T=2/3", "T=1")}


def temporal_data() -> dict[str, Any]:
    """Every (setting, method) pair, single-frame and temporal, from one ``evaluate`` call each
    (about 25 min of one core, nearly all of it GROWL training)."""
    rows = []
    for data, protocol, train in SETTINGS:
        train_frames = [f for name in train for f in frames(name)] or None
        for label, method in METHODS:
            t0 = time.perf_counter()
            result = evaluate(method, frames(data), protocol, {}, train_frames, SEEDS, temporal=True)
            seconds = time.perf_counter() - t0
            n = result["summary"]["runs"]
            rows.append(
                {
                    "setting": setting_name(data, protocol, train),
                    "method": label,
                    "runs": n,
                    "single": _scores(result["summary"], n),
                    "temporal": _scores(result["temporal_summary"], n),
                    "memories": [r["temporal"]["memory"] for r in result["runs"]],
                    "filtered": result["runs"][0]["temporal"]["filtered"],
                    "per_run_f1_23": [
                        [r["scores"]["T=2/3"]["f1"], r["temporal"]["scores"]["T=2/3"]["f1"]] for r in result["runs"]
                    ],
                    "command": command(method, {}, SEEDS if method == "growl" else None, data, protocol, train, "head")
                    + " --temporal",
                    "seconds": seconds,
                }
            )
            t = rows[-1]
            print(
                f"{t['setting']} {label}: single {t['single']['T=2/3']['f1']['mean']:.3f} "
                f"temporal {t['temporal']['T=2/3']['f1']['mean']:.3f} memories {t['memories']} ({seconds:.0f} s)",
                file=sys.stderr,
                flush=True,
            )
    return {"seeds": SEEDS, "rows": rows}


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
                losses.append(f"{r['setting']} at {t} ({b:.3f} against {a:.3f})")
    out.append(
        "- Temporal does not lose on any other setting (GROWL best, F1 at T=2/3 and T=1): "
        + ("**met**." if not losses else "**not met**: loses on " + "; ".join(losses) + ".")
    )
    return out


def temporal_section(data: dict[str, Any]) -> str:
    rows, commands = [], []
    for r in data["rows"]:
        for mode, label in (("single", "single frame"), ("temporal", "temporal")):
            s = r[mode]
            cells = [cell(s[t][k]) for t in ("T=2/3", "T=1") for k in ("precision", "recall", "f1")]
            memo = ", ".join(f"{m:g}" for m in r["memories"]) if mode == "temporal" else ""
            rows.append(f"| {r['setting']} | {r['method']} | {label} | " + " | ".join(cells) + f" | {memo} | {r['runs']} |")
        commands.append(command_line(r["command"], r["seconds"]))
    return "\n".join(
        [
            "## Temporal grouping (causal, same models)",
            "",
            "Grouping that uses the past (services/grouper/temporal): per pair of tracked ids, an exponentially",
            "filtered score, `memory * previous + (1 - memory) * current`, restarted for a person new to the",
            "stream; groups are cut from the filtered scores by the method's own step. GROWL filters its link",
            "probabilities and cuts them with its own threshold and rule; GCFF, which has no probabilities,",
            "filters co-membership (1 when a frame groups the pair) and cuts by average linkage at 1/2. `memory`",
            "per frame is chosen per split on the validation frames alone, processed as streams in time order",
            "(one stream per sequence and contiguous run of the file; candidates 0 to 0.9, 0 being the",
            "single-frame method, ties to the smaller), by Setti F1 at T=2/3; each test block is then processed",
            "as one stream per sequence, in time order, from a fresh filter. Protocols as in the grouping",
            "table. Single-frame and temporal figures of a row pair are the same fitted model in the same run;",
            f"GROWL is trained with {data['seeds']} seed per split (± is the std over folds, ddof = 1).",
            "",
            "| setting | method | mode | P @2/3 | R @2/3 | F1 @2/3 | P @1 | R @1 | F1 @1 | memory per run | runs |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *rows,
            "",
            "Targets of issue 17:",
            "",
            *_targets(data["rows"]),
            "",
            "Reproduce with `python -m benchmarks.make_results --section temporal-grouping`, or one row pair with",
            "(the time each took here on one shared core is noted):",
            "",
            *commands,
        ]
    )
