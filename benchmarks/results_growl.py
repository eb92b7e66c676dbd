"""The GROWL sections of docs/RESULTS.md: ``growl`` (cross-dataset transfer, ablations, speed, figures),
``growl-seeds`` (the seed study) and ``growl-paper`` (the paper's protocol).

    python -m benchmarks.make_results --section growl      # after the grouping section (reads its JSON)

Environment knobs (defaults in brackets): GROWL_SEEDS [5] training seeds on the honest protocols,
GROWL_PAPER_REPEATS [30, as in the paper] random splits of the paper protocol,
GROWL_ABLATION_DATA [salsa_ps,salsa_cpp] which ablation settings run. The shared 2-core machine
could not run everything at once; the section says which subset it holds.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.growl_seed_runs import seed_runs
from benchmarks.make_results import ROOT, load_data
from benchmarks.results_common import SEEDS, cell, command_line, frames, per_seed_means, setting_label, stat_of, values_cell
from benchmarks.results_grouping import SETTINGS, command, f1_table
from services.grouper.evaluation import evaluate, score_predictions
from services.grouper.growl.config import ABLATIONS
from services.grouper.methods import make_method
from services.grouper.plots.drawing import draw_frame_comparison, draw_summary, write_png
from services.grouper.protocols import paper_splits, temporal_holdout

FIGURES = ROOT / "docs" / "figures"  # the benchmarks write into a checkout
PAPER_REPEATS = int(os.environ.get("GROWL_PAPER_REPEATS", "30"))
# The published repository's own CSV (REFERENCES.md §1.8): 5 runs, salsa_ps random 40 % test, leaky
# test-time graph, lenient scorer, mean of per-frame F1. The paper's PDF table was not in our sources.
PUBLISHED_PS_RUNS = (0.987, 0.927, 0.010, 0.992, 0.982)
ABLATION_SETTINGS = tuple(
    s
    for s in (("salsa_ps", "temporal", None), ("salsa_cpp", "cross", "salsa_ps"))
    if s[0] in os.environ.get("GROWL_ABLATION_DATA", "salsa_ps,salsa_cpp").split(",")
)
TRANSFER_TARGETS = ("cocktail_party", "coffeebreak")
TRANSFER_TRAIN = ("salsa_ps", "salsa_cpp")
TRANSFER_METHODS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("GROWL best", "growl", {}),
    ("GCFF", "gcff", {}),
    ("REFORM", "reform", {}),
    ("proximity", "proximity", {}),
)

Log = Callable[[str], None]


def _print(message: str) -> None:
    print(message, flush=True)


def seeds_data(log: Log = _print) -> dict[str, Any]:
    """``best`` over SEEDS seeds on each honest protocol (runs read from, or added to, the run store of
    ``growl_seed_runs``), each against the strongest baseline of the grouping section's data."""
    baselines = f1_table(load_data("grouping"))
    jobs = [("best", data, protocol, (train,) if train else ()) for data, protocol, train, _ in SETTINGS]
    rows = []
    for (data, protocol, train, _), (f23, f1, seconds) in zip(SETTINGS, seed_runs(jobs)):
        setting = setting_label(data, protocol, train)
        base = {m: v for m, v in baselines.get(setting, {}).items() if not m.startswith("GROWL") and m != "one-group"}
        best23 = max(base.items(), key=lambda kv: kv[1][0]) if base else None
        best1 = max(base.items(), key=lambda kv: kv[1][1]) if base else None
        rows.append(
            {
                "setting": setting,
                "f1_23": stat_of(f23, keep_values=True),
                "f1_1": stat_of(f1, keep_values=True),
                "best_baseline_23": {"method": best23[0], "f1": best23[1][0]} if best23 else None,
                "best_baseline_1": {"method": best1[0], "f1": best1[1][1]} if best1 else None,
                "beats_both": bool(best23 and best1 and np.mean(f23) > best23[1][0] and np.mean(f1) > best1[1][1]),
                "command": command("growl", {}, SEEDS, data, protocol, train, "head"),
                "seconds": seconds,
            }
        )
        log(f"seeds {setting}: {np.mean(f23):.3f} / {np.mean(f1):.3f}")
    return {"seeds": SEEDS, "rows": rows}


def paper_data(log: Log = _print) -> dict[str, Any]:
    """Train on a random 60 % of salsa_ps (GROWL's split; 20 % of it held out for validation), test on
    the other 40 %, on all of salsa_cpp, and on salsa_all minus the training frames."""
    ps, cpp = frames("salsa_ps"), frames("salsa_cpp")
    splits = paper_splits(ps, seeds=PAPER_REPEATS)
    rows = []
    methods: tuple[tuple[str, str, dict[str, Any]], ...] = (
        ("GROWL paper", "growl-paper", {}),
        ("GROWL best", "growl", {}),
        ("GCFF", "gcff", {}),
    )
    for label, method, params in methods:
        t0 = time.perf_counter()
        scores: dict[str, list[dict[str, Any]]] = {"ps": [], "cpp": [], "all": []}
        for k, split in enumerate(splits):
            p = dict(params)
            if method.startswith("growl"):
                p["seed"] = k
            est = make_method(method, **p).fit(split.train, split.validation)
            pred_ps = [est.predict(f) for f in split.test]
            pred_cpp = [est.predict(f) for f in cpp]
            scores["ps"].append(score_predictions(split.test, pred_ps))
            scores["cpp"].append(score_predictions(cpp, pred_cpp))
            scores["all"].append(score_predictions(list(split.test) + cpp, pred_ps + pred_cpp))
        rows.append(
            {
                "method": label,
                "scores": {
                    part: {
                        "T=2/3": stat_of([x["T=2/3"]["f1"] for x in s]),
                        "T=1": stat_of([x["T=1"]["f1"] for x in s]),
                        "compat": stat_of([x["growl_compat"]["f1"] for x in s]),
                    }
                    for part, s in scores.items()
                },
                "published": stat_of(PUBLISHED_PS_RUNS) if method == "growl-paper" else None,
                "seconds": time.perf_counter() - t0,
            }
        )
        log(f"paper protocol {label}: {time.perf_counter() - t0:.0f} s")
    commands = [
        {
            "command": "python -m benchmarks.make_results --section growl-paper",
            "note": f"GROWL_PAPER_REPEATS={PAPER_REPEATS} random splits",
        },
        {
            "command": command("growl-paper", {}, PAPER_REPEATS, "salsa_ps", "paper", None, "head"),
            "note": "the salsa_ps test part only",
        },
    ]
    return {"repeats": PAPER_REPEATS, "rows": rows, "commands": commands}


def transfer_data(log: Log = _print) -> list[dict[str, Any]]:
    """Train on both SALSA sessions (last 20 % of the joined file order as validation), test elsewhere.
    GROWL over SEEDS training seeds (from the run store); the baselines are deterministic."""
    salsa = frames("salsa_ps") + frames("salsa_cpp")
    growl_runs = dict(zip(TRANSFER_TARGETS, seed_runs([("best", t, "cross", TRANSFER_TRAIN) for t in TRANSFER_TARGETS])))
    rows = []
    for target in TRANSFER_TARGETS:
        for label, method, params in TRANSFER_METHODS:
            seeds = SEEDS if method == "growl" else None
            model = None
            if method == "growl":
                f23, f1, seconds = growl_runs[target]
            else:
                t0 = time.perf_counter()
                res = evaluate(method, frames(target), "cross", params, salsa, seeds)
                f23, f1, seconds = per_seed_means(res, "T=2/3"), per_seed_means(res, "T=1"), time.perf_counter() - t0
                model = res["runs"][0]["model_id"]
            rows.append(
                {
                    "setting": f"SALSA (ps + cpp) -> {target}",
                    "method": label,
                    "f1_23": stat_of(f23, keep_values=method == "growl"),
                    "f1_1": stat_of(f1),
                    "model": model,
                    "command": command(method, params, seeds, target, "cross", TRANSFER_TRAIN, "head"),
                    "seconds": seconds,
                }
            )
            log(f"transfer {target} {label}: {np.mean(f23):.3f}")
    return rows


def ablation_data(log: Log = _print) -> dict[str, Any]:
    """Seed 0 of every configuration of ``ABLATIONS`` on each of ``ABLATION_SETTINGS``."""
    settings = [setting_label(data, protocol, train) for data, protocol, train in ABLATION_SETTINGS]
    scores: dict[str, list[dict[str, float]]] = {name: [] for name in ABLATIONS}
    commands = []
    for data, protocol, train in ABLATION_SETTINGS:
        for name in ABLATIONS:
            method = "growl-paper" if name.startswith("paper") else "growl"
            params = {"config": name}
            t0 = time.perf_counter()
            s = evaluate(method, frames(data), protocol, params, frames(train) if train else None, None)["summary"]
            scores[name].append({"T=2/3": s["T=2/3"]["f1"]["mean"], "T=1": s["T=1"]["f1"]["mean"]})
            commands.append(
                {"command": command(method, params, None, data, protocol, train, "head"), "seconds": time.perf_counter() - t0}
            )
            log(f"ablation {name} {data}: {scores[name][-1]}")
    rows = [{"label": label, "name": name, "f1": scores[name]} for name, (label, _) in ABLATIONS.items()]
    return {"data": [s[0] for s in ABLATION_SETTINGS], "settings": settings, "rows": rows, "commands": commands}


def figures_data() -> list[dict[str, str]]:
    """Draw the summary of the grouping section's data and one GROWL frame; the images' links."""
    FIGURES.mkdir(parents=True, exist_ok=True)
    out = []
    table = f1_table(load_data("grouping"))
    if table:
        write_png(FIGURES / "grouping_f1.png", draw_summary(table))
        out.append({"alt": "F1 per setting and method", "path": "figures/grouping_f1.png"})
    cpp = frames("salsa_cpp")
    fit, val = temporal_holdout(frames("salsa_ps"))
    est = make_method("growl").fit(fit, val)
    frame = cpp[len(cpp) // 2]
    write_png(
        FIGURES / "growl_frame.png",
        draw_frame_comparison(
            frame,
            est.predict(frame),
            est.pair_probabilities(frame),
            title=f"GROWL best trained on salsa_ps, salsa_cpp frame {frame.frame}",
        ),
    )
    out.append({"alt": "GROWL on a held-out salsa_cpp frame", "path": "figures/growl_frame.png"})
    return out


def growl_data(log: Log = _print) -> dict[str, Any]:
    """The ``growl`` section's figures: transfer (GROWL from the run store), ablations, speed, figures."""
    from benchmarks.bench_growl import inference_data

    return {
        "seeds": SEEDS,
        "transfer": transfer_data(log),
        "ablations": ablation_data(log),
        "speed": inference_data(),
        "figures": figures_data(),
    }


def seeds_section(data: dict[str, Any]) -> str:
    """The ``growl-seeds`` section: ``best`` over the seeds on each honest protocol."""
    rows, cmds = [], []
    for r in data["rows"]:
        b23, b1 = (
            r["best_baseline_23"] or {"method": "-", "f1": float("nan")},
            r["best_baseline_1"] or {"method": "-", "f1": float("nan")},
        )
        rows.append(
            f"| {r['setting']} | {cell(r['f1_23'])} | {cell(r['f1_1'])} | {values_cell(r['f1_23'])} | "
            f"{b23['f1']:.3f} ({b23['method']}) | "
            f"{b1['f1']:.3f} ({b1['method']}) | {'yes' if r['beats_both'] else 'no'} |"
        )
        cmds.append(command_line(r["command"], r["seconds"]))
    return "\n".join(
        [
            "## GROWL over training seeds",
            "",
            f"### `best` over {data['seeds']} training seeds, against the strongest baseline of the grouping table",
            "",
            "Per seed the protocol's score (mean over folds for folds5), then mean ± std over seeds. The best",
            "baseline is read from the grouping section's table (same frames, same protocol).",
            "",
            "| setting | GROWL best F1 @2/3 | GROWL best F1 @1 | per seed F1 @2/3 | "
            "best baseline F1 @2/3 | best baseline F1 @1 | beats both |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            *rows,
            "",
            *cmds,
            "",
        ]
    )


def paper_section(data: dict[str, Any]) -> str:
    """The ``growl-paper`` section: the paper's protocol over its random splits."""
    rows = []
    for r in data["rows"]:
        cells = [cell(r["scores"][part][key]) for part in ("ps", "cpp", "all") for key in ("T=2/3", "T=1", "compat")]
        rows.append(f"| {r['method']} | " + " | ".join(cells) + f" | {cell(r['published']) if r['published'] else ''} |")
    return "\n".join(
        [
            "## GROWL under the paper's protocol",
            "",
            f"### The paper's protocol (random 60/40 frames of salsa_ps, {data['repeats']} repeats, TEMPORALLY LEAKY)",
            "",
            "Training: a random 60 % of salsa_ps frames (a fifth of it held out as validation); test: the other",
            "40 % (ps), all of salsa_cpp (cpp), and salsa_all minus the training frames (all). Mean ± std over",
            'repeats; compat = the paper\'s lenient scorer (common/growl_compat_metric.py). "Published" is the',
            "public GROWL repository's own CSV of 5 runs on the ps test part (REFERENCES.md §1.8; the paper's PDF",
            "table was not among our sources), scored by that lenient scorer.",
            "",
            "| method | ps F1 @2/3 | ps F1 @1 | ps compat | cpp F1 @2/3 | cpp F1 @1 | cpp compat | "
            "all F1 @2/3 | all F1 @1 | all compat | published (ps, compat) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *rows,
            "",
            "Why ours differ from the published figures: (1) the published test graph is the test frame's",
            "ground-truth groups, so every embedding already averages over its true group mates — a leak our",
            "model does not have; (2) the published scorer is lenient (no predicted-group size check, unmatched",
            "groups dropped, a 0.01 floor, mean of per-frame F1: one big group scores 1.0), so its column",
            "overstates any method (compare compat with Setti here); (3) the random frame split puts near-identical",
            "3-s neighbours on both sides, so ps is an interpolation test — cpp and the honest protocols are not;",
            "(4) runs were filtered and selected on test data there, and one published run collapsed (0.010).",
            "",
            *(command_line(c["command"], note=c["note"]) for c in data["commands"]),
            "",
        ]
    )


def growl_section(data: dict[str, Any]) -> str:
    """The ``growl`` section: transfer, ablations, speed and figures."""
    from benchmarks.bench_growl import inference_lines

    transfer_rows = []
    for r in data["transfer"]:
        model = f"{len(r['f1_23']['values'])} seeds: {values_cell(r['f1_23'])}" if r["model"] is None else r["model"]
        transfer_rows.append(f"| {r['setting']} | {r['method']} | {cell(r['f1_23'])} | {cell(r['f1_1'])} | {model} |")
    ab = data["ablations"]
    ablation_rows = [
        "| configuration | name | " + " | ".join(f"{h} F1 @2/3 / @1" for h in ab["settings"]) + " |",
        "|" + " --- |" * (2 + len(ab["settings"])),
        *(
            f"| {r['label']} | `{r['name']}` | " + " | ".join(f"{c['T=2/3']:.3f} / {c['T=1']:.3f}" for c in r["f1"]) + " |"
            for r in ab["rows"]
        ),
    ]
    return "\n".join(
        [
            "## GROWL",
            "",
            "GROWL here is leakage-free: the encoder's graph is built from positions only (fully connected for",
            "`paper`, people within 3 m for `best`), the same way in training and at test (the published code",
            "aggregates over the test frame's ground-truth groups, REFERENCES.md §1.6). `paper` = the paper's",
            "text: raw (x, y, θ), embedding 20, 100 epochs, Adam, BCE with negative injection, threshold 0.5,",
            "connected components. `best` = egocentric pair geometry in the messages (rotation/translation",
            "invariant), pair features (distance, bearings, effort angle, focal-point distances; distances capped",
            "at 6 m) in a symmetric decoder, class-balanced loss, threshold and checkpoint chosen on validation",
            "frames, average-linkage grouping, scene augmentation, 3 m radius graph, and three networks trained with",
            "different seeds merged into one whose link logit is the mean of theirs (`best-single` is one of them;",
            "services/grouper/growl/config.py, growl/ensemble.py).",
            "Setti F1 throughout; protocols as in the grouping section.",
            "",
            f"Generated with GROWL_ABLATION_DATA={','.join(ab['data'])} "
            "(benchmarks/results_growl.py; the shared 2-core machine did not allow the full study in time).",
            "",
            "The seed study and the paper's protocol are the `growl-seeds` and `growl-paper` sections below.",
            "",
            "### Cross-dataset transfer (train on both SALSA sessions, test on another dataset)",
            "",
            f"GROWL: mean ± std over {data['seeds']} training seeds (per seed F1 @2/3 in the last column); the",
            "baselines are deterministic (the model each selected on validation is named).",
            "",
            "| setting | method | F1 @2/3 | F1 @1 | model (GROWL: per seed F1 @2/3) |",
            "| --- | --- | --- | --- | --- |",
            *transfer_rows,
            "",
            *(command_line(r["command"], r["seconds"]) for r in data["transfer"]),
            "",
            "### Ablations (seed 0; each row switches one thing)",
            "",
            *ablation_rows,
            "",
            *(command_line(c["command"], c["seconds"]) for c in ab["commands"]),
            "",
            "### Speed (one core) — `python -m benchmarks.bench_growl --no-training`",
            "",
            *inference_lines(data["speed"]),
            "",
            "### Figures — `python -m services.grouper plot summary --out docs/figures/grouping_f1.png`",
            "",
            *(f"![{f['alt']}]({f['path']})" for f in data["figures"]),
        ]
    )
