"""The GROWL sections of docs/RESULTS.md: ``growl`` (cross-dataset transfer, ablations, speed, figures),
``growl-seeds`` (the seed study) and ``growl-paper`` (the paper's protocol).

    python -m benchmarks.make_results --section growl      # after the grouping section (reads its table)

Environment knobs (defaults in brackets): GROWL_SEEDS [5] training seeds on the honest protocols,
GROWL_PAPER_REPEATS [30, as in the paper] random splits of the paper protocol,
GROWL_ABLATION_DATA [salsa_ps,salsa_cpp] which ablation settings run. The shared 2-core machine
could not run everything at once; the section says which subset it holds.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from benchmarks.results_grouping import DATASETS, SETTINGS, command
from common.scene import Frame
from common.scene_io import read_frames
from services.grouper.evaluation import evaluate, score_predictions
from services.grouper.growl.config import ABLATIONS
from services.grouper.methods import make_method
from services.grouper.plots.drawing import draw_frame_comparison, draw_summary, parse_results_table, write_png
from services.grouper.protocols import paper_splits, temporal_holdout

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "RESULTS.md"
FIGURES = ROOT / "docs" / "figures"
SEEDS = int(os.environ.get("GROWL_SEEDS", "5"))
PAPER_REPEATS = int(os.environ.get("GROWL_PAPER_REPEATS", "30"))
# The published repository's own CSV (REFERENCES.md §1.8): 5 runs, salsa_ps random 40 % test, leaky
# test-time graph, lenient scorer, mean of per-frame F1. The paper's PDF table was not in our sources.
PUBLISHED_PS_RUNS = (0.987, 0.927, 0.010, 0.992, 0.982)
ABLATION_SETTINGS = tuple(
    s for s in (("salsa_ps", "temporal", None), ("salsa_cpp", "cross", "salsa_ps"))
    if s[0] in os.environ.get("GROWL_ABLATION_DATA", "salsa_ps,salsa_cpp").split(",")
)
TRANSFER_TARGETS = ("cocktail_party", "coffeebreak")
TRANSFER_TRAIN = ("salsa_ps", "salsa_cpp")
TRANSFER_METHODS = (("GROWL best", "growl", {}), ("GCFF", "gcff", {}), ("REFORM", "reform", {}), ("proximity", "proximity", {}))

_cache: dict[str, list[Frame]] = {}


def frames(name: str) -> list[Frame]:
    if name not in _cache:
        _cache[name] = read_frames(DATASETS / name / "frames.jsonl")
    return _cache[name]


def per_seed_means(result: dict[str, Any], key: str) -> list[float]:
    """The protocol's F1 at ``key`` per training seed (mean over folds), seeds in order."""
    by_seed: dict[int, list[float]] = {}
    for run in result["runs"]:
        by_seed.setdefault(int(run.get("seed", 0)), []).append(run["scores"][key]["f1"])
    return [float(np.mean(v)) for _, v in sorted(by_seed.items())]


def mean_std_cell(values: Sequence[float]) -> str:
    a = np.asarray(values, dtype=float)
    return f"{a.mean():.3f} ± {a.std(ddof=1):.3f}" if a.size > 1 else f"{a.mean():.3f}"


def _setting(data: str, protocol: str, train: str | None) -> str:
    return f"{data} ({protocol}{', trained on ' + train if train else ''})"


def seed_table(log: Callable[[str], None]) -> tuple[list[str], list[str]]:
    """Best over SEEDS seeds: per seed the protocol's mean F1 (over folds), then mean ± std over seeds
    (runs stored by ``growl_seed_runs``, so a setting already measured is not trained again)."""
    from benchmarks.growl_seed_runs import seed_runs  # here, not at the top: that module imports this one

    baselines = parse_results_table(RESULTS.read_text(encoding="utf-8")) if RESULTS.is_file() else {}
    jobs = [("best", data, protocol, (train,) if train else ()) for data, protocol, train, _ in SETTINGS]
    rows, cmds = [], []
    for (data, protocol, train, _), (f23, f1, seconds) in zip(SETTINGS, seed_runs(jobs)):
        setting = _setting(data, protocol, train)
        base = {m: v for m, v in baselines.get(setting, {}).items() if not m.startswith("GROWL") and m != "one-group"}
        best23 = max(base.items(), key=lambda kv: kv[1][0]) if base else ("-", (float("nan"),) * 2)
        best1 = max(base.items(), key=lambda kv: kv[1][1]) if base else ("-", (float("nan"),) * 2)
        beats = bool(base) and np.mean(f23) > best23[1][0] and np.mean(f1) > best1[1][1]
        per = ", ".join(f"{a:.3f}" for a in f23)
        rows.append(
            f"| {setting} | {mean_std_cell(f23)} | {mean_std_cell(f1)} | {per} | {best23[1][0]:.3f} ({best23[0]}) | {best1[1][1]:.3f} ({best1[0]}) | "
            f"{'yes' if beats else 'no'} |"
        )
        cmds.append(f"    {command('growl', {}, SEEDS, data, protocol, train, 'head')}   # {seconds:.0f} s")
        log(f"seeds {setting}: {np.mean(f23):.3f} / {np.mean(f1):.3f}")
    return rows, cmds


def paper_protocol(log: Callable[[str], None]) -> tuple[list[str], list[str]]:
    """Train on a random 60 % of salsa_ps (GROWL's split; 20 % of it held out for validation), test on
    the other 40 %, on all of salsa_cpp, and on salsa_all minus the training frames."""
    ps, cpp = frames("salsa_ps"), frames("salsa_cpp")
    splits = paper_splits(ps, seeds=PAPER_REPEATS)
    rows = []
    for label, method, params in (("GROWL paper", "growl-paper", {}), ("GROWL best", "growl", {}), ("GCFF", "gcff", {})):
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
        cells = []
        for key in ("ps", "cpp", "all"):
            s = scores[key]
            cells += [mean_std_cell([x["T=2/3"]["f1"] for x in s]), mean_std_cell([x["T=1"]["f1"] for x in s]), mean_std_cell([x["growl_compat"]["f1"] for x in s])]
        published = f"{np.mean(PUBLISHED_PS_RUNS):.3f} ± {np.std(PUBLISHED_PS_RUNS, ddof=1):.3f}" if method == "growl-paper" else ""
        rows.append(f"| {label} | " + " | ".join(cells) + f" | {published} |")
        log(f"paper protocol {label}: {time.perf_counter() - t0:.0f} s")
    cmd = f"    python -m benchmarks.make_results --section growl-paper   # GROWL_PAPER_REPEATS={PAPER_REPEATS} random splits"
    single = f"    {command('growl-paper', {}, PAPER_REPEATS, 'salsa_ps', 'paper', None, 'head')}   # the salsa_ps test part only"
    return rows, [cmd, single]


def transfer_table(log: Callable[[str], None]) -> tuple[list[str], list[str]]:
    """Train on both SALSA sessions (last 20 % of the joined file order as validation), test elsewhere.
    GROWL over SEEDS training seeds (mean ± std of the per-seed scores); the baselines are deterministic."""
    from benchmarks.growl_seed_runs import seed_runs  # here, not at the top: that module imports this one

    salsa = frames("salsa_ps") + frames("salsa_cpp")
    growl_runs = dict(zip(TRANSFER_TARGETS, seed_runs([("best", t, "cross", TRANSFER_TRAIN) for t in TRANSFER_TARGETS])))
    rows, cmds = [], []
    for target in TRANSFER_TARGETS:
        for label, method, params in TRANSFER_METHODS:
            seeds = SEEDS if method == "growl" else None
            if method == "growl":
                f23, f1, seconds = growl_runs[target]
                model = f"{len(f23)} seeds: " + ", ".join(f"{v:.3f}" for v in f23)
            else:
                t0 = time.perf_counter()
                res = evaluate(method, frames(target), "cross", params, salsa, seeds)
                f23, f1, seconds = per_seed_means(res, "T=2/3"), per_seed_means(res, "T=1"), time.perf_counter() - t0
                model = res["runs"][0]["model_id"]
            rows.append(f"| SALSA (ps + cpp) -> {target} | {label} | {mean_std_cell(f23)} | {mean_std_cell(f1)} | {model} |")
            cmds.append(f"    {command(method, params, seeds, target, 'cross', TRANSFER_TRAIN, 'head')}   # {seconds:.0f} s")
            log(f"transfer {target} {label}: {np.mean(f23):.3f}")
    return rows, cmds


def ablation_table(log: Callable[[str], None]) -> tuple[list[str], list[str]]:
    header_cells = []
    results: dict[str, list[str]] = {name: [] for name in ABLATIONS}
    cmds = []
    for data, protocol, train in ABLATION_SETTINGS:
        header_cells.append(_setting(data, protocol, train))
        for name, (label, _) in ABLATIONS.items():
            method = "growl-paper" if name.startswith("paper") else "growl"
            params = {"config": name}
            t0 = time.perf_counter()
            res = evaluate(method, frames(data), protocol, params, frames(train) if train else None, None)
            s = res["summary"]
            results[name].append(f"{s['T=2/3']['f1']['mean']:.3f} / {s['T=1']['f1']['mean']:.3f}")
            cmds.append(f"    {command(method, params, None, data, protocol, train, 'head')}   # {time.perf_counter() - t0:.0f} s")
            log(f"ablation {name} {data}: {results[name][-1]}")
    head = "| configuration | name | " + " | ".join(f"{h} F1 @2/3 / @1" for h in header_cells) + " |"
    rows = [head, "|" + " --- |" * (2 + len(header_cells))]
    rows += [f"| {label} | `{name}` | " + " | ".join(results[name]) + " |" for name, (label, _) in ABLATIONS.items()]
    return rows, cmds


def speed_lines() -> list[str]:
    from benchmarks.bench_growl import inference_rows

    return inference_rows()


def figures() -> list[str]:
    FIGURES.mkdir(parents=True, exist_ok=True)
    out = []
    if RESULTS.is_file():
        table = parse_results_table(RESULTS.read_text(encoding="utf-8"))
        if table:
            write_png(FIGURES / "grouping_f1.png", draw_summary(table))
            out.append("![F1 per setting and method](figures/grouping_f1.png)")
    cpp = frames("salsa_cpp")
    fit, val = temporal_holdout(frames("salsa_ps"))
    est = make_method("growl").fit(fit, val)
    frame = cpp[len(cpp) // 2]
    write_png(FIGURES / "growl_frame.png", draw_frame_comparison(frame, est.predict(frame), est.pair_probabilities(frame),
                                                                  title=f"GROWL best trained on salsa_ps, salsa_cpp frame {frame.frame}"))
    out.append("![GROWL on a held-out salsa_cpp frame](figures/growl_frame.png)")
    return out


def seeds_section(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> str:
    """The ``growl-seeds`` section: ``best`` over SEEDS training seeds on each honest protocol."""
    seed_rows, seed_cmds = seed_table(log)
    return "\n".join(
        [
            "## GROWL over training seeds",
            "",
            f"### `best` over {SEEDS} training seeds, against the strongest baseline of the grouping table",
            "",
            "Per seed the protocol's score (mean over folds for folds5), then mean ± std over seeds. The best",
            "baseline is read from the grouping section's table (same frames, same protocol).",
            "",
            "| setting | GROWL best F1 @2/3 | GROWL best F1 @1 | per seed F1 @2/3 | best baseline F1 @2/3 | best baseline F1 @1 | beats both |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            *seed_rows,
            "",
            *seed_cmds,
            "",
        ]
    )


def paper_section(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> str:
    """The ``growl-paper`` section: the paper's protocol over PAPER_REPEATS random splits."""
    paper_rows, paper_cmds = paper_protocol(log)
    return "\n".join(
        [
            "## GROWL under the paper's protocol",
            "",
            f"### The paper's protocol (random 60/40 frames of salsa_ps, {PAPER_REPEATS} repeats, TEMPORALLY LEAKY)",
            "",
            "Training: a random 60 % of salsa_ps frames (a fifth of it held out as validation); test: the other",
            "40 % (ps), all of salsa_cpp (cpp), and salsa_all minus the training frames (all). Mean ± std over",
            "repeats; compat = the paper's lenient scorer (common/growl_compat_metric.py). \"Published\" is the",
            "public GROWL repository's own CSV of 5 runs on the ps test part (REFERENCES.md §1.8; the paper's PDF",
            "table was not among our sources), scored by that lenient scorer.",
            "",
            "| method | ps F1 @2/3 | ps F1 @1 | ps compat | cpp F1 @2/3 | cpp F1 @1 | cpp compat | all F1 @2/3 | all F1 @1 | all compat | published (ps, compat) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *paper_rows,
            "",
            "Why ours differ from the published figures: (1) the published test graph is the test frame's",
            "ground-truth groups, so every embedding already averages over its true group mates — a leak our",
            "model does not have; (2) the published scorer is lenient (no predicted-group size check, unmatched",
            "groups dropped, a 0.01 floor, mean of per-frame F1: one big group scores 1.0), so its column",
            "overstates any method (compare compat with Setti here); (3) the random frame split puts near-identical",
            "3-s neighbours on both sides, so ps is an interpolation test — cpp and the honest protocols are not;",
            "(4) runs were filtered and selected on test data there, and one published run collapsed (0.010).",
            "",
            *paper_cmds,
            "",
        ]
    )


def growl_section(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> str:
    transfer_rows, transfer_cmds = transfer_table(log)
    ablation_rows, ablation_cmds = ablation_table(log)
    speed = speed_lines()
    figs = figures()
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
            f"Generated with GROWL_ABLATION_DATA={','.join(s[0] for s in ABLATION_SETTINGS)} "
            "(benchmarks/results_growl.py; the shared 2-core machine did not allow the full study in time).",
            "",
            "The seed study and the paper's protocol are the `growl-seeds` and `growl-paper` sections below.",
            "",
            "### Cross-dataset transfer (train on both SALSA sessions, test on another dataset)",
            "",
            f"GROWL: mean ± std over {SEEDS} training seeds (per seed F1 @2/3 in the last column); the",
            "baselines are deterministic (the model each selected on validation is named).",
            "",
            "| setting | method | F1 @2/3 | F1 @1 | model (GROWL: per seed F1 @2/3) |",
            "| --- | --- | --- | --- | --- |",
            *transfer_rows,
            "",
            *transfer_cmds,
            "",
            "### Ablations (seed 0; each row switches one thing)",
            "",
            *ablation_rows,
            "",
            *ablation_cmds,
            "",
            "### Speed (one core) — `python -m benchmarks.bench_growl --no-training`",
            "",
            *speed,
            "",
            "### Figures — `python -m services.grouper plot summary --out docs/figures/grouping_f1.png`",
            "",
            *figs,
        ]
    )
