"""The reusable evaluation loop: fit a method on each split's training part, predict its test part, score.

Every split of a protocol (``protocols.py``) is run; a method with a ``seed`` parameter is also run
over ``seeds`` training seeds on protocols whose splits are fixed. Test frames are scored with
Setti's metric at T = 2/3 and T = 1 (the canonical numbers) and, for comparison with the GROWL
paper only, with the GROWL-compatible scorer. The result is a plain dict ready for ``json.dumps``:
per-run scores and a summary of mean ± std over runs (std with ddof = 1; 0 for a single run).

With ``temporal=True`` each run also scores the causal temporal mode (``services/grouper/temporal``)
with the same fitted model: its filter factor is chosen on the split's validation frames processed
as streams in time order, then every test stream is processed in time order from a fresh filter.
Both the single-frame and the temporal scores of one model come from the same run.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from common import growl_compat_metric
from common.group_metric import TWO_THIRDS, score_frames
from common.paired_bootstrap import PairedRun, frame_precision_recall, paired_difference
from common.scene import Frame
from services.grouper.estimator import GroupEstimator
from services.grouper.methods import make_method
from services.grouper.protocols import Split, make_splits, with_auxiliary_training
from services.grouper.temporal.frame_scores import FrameScorer
from services.grouper.temporal.selection import choose_memory, describe, run_streams, stream_scores
from services.grouper.temporal.stream import EXPONENTIAL
from services.grouper.temporal.streams import split_streams

THRESHOLDS = {"T=2/3": TWO_THIRDS, "T=1": 1.0}
LEAKY_PROTOCOLS = {"paper": "random frame-level split of a 3-s sequence: temporally leaky, for paper comparison only"}
SUMMARY_KEYS = ("precision", "recall", "f1", "mean_frame_f1")


def score_predictions(test: Sequence[Frame], predictions: Sequence[Sequence[Sequence[str]]]) -> dict[str, Any]:
    """Setti scores at both thresholds plus the GROWL-compatible score, as dicts."""
    truths = [f.groups for f in test]
    out: dict[str, Any] = {name: score_frames(truths, predictions, t).as_dict() for name, t in THRESHOLDS.items()}
    out["growl_compat"] = growl_compat_metric.score_frames(truths, predictions, ids=[f.ids for f in test]).as_dict()
    return out


def run_split(
    method: str,
    params: dict[str, Any],
    split: Split,
    estimator_factory: Callable[..., GroupEstimator] = make_method,
    temporal: bool = False,
    positions: dict[int, int] | None = None,
) -> dict[str, Any]:
    """Fit on ``split.train`` (choosing on ``split.validation``), predict and score ``split.test``.

    ``temporal``: also score the temporal mode of the same fitted model (``run["temporal"]``);
    ``positions`` (``id(frame)`` -> index in its file) lets streams break where frames are not
    consecutive."""
    estimator = estimator_factory(method, **params)
    t0 = time.perf_counter()
    estimator.fit(split.train, split.validation or None)
    fit_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    predictions = [estimator.predict(f) for f in split.test]
    predict_s = time.perf_counter() - t0
    extra: dict[str, Any] = {}
    if temporal:
        extra["temporal"] = run_temporal(estimator, split, positions, predictions)
    return {
        "split": split.name,
        "n_train": len(split.train),
        "n_validation": len(split.validation),
        "n_test": len(split.test),
        "model_id": getattr(estimator, "model_id", repr(estimator)),
        "sha256": getattr(estimator, "sha256", ""),
        "params": _jsonable(estimator.get_params()),
        "fitted": _jsonable(estimator.fitted_attributes()),
        "fit_s": fit_s,
        "predict_ms_per_frame": 1000.0 * predict_s / max(1, len(split.test)),
        "scores": score_predictions(split.test, predictions),
        **extra,
    }


def run_temporal(
    estimator: GroupEstimator,
    split: Split,
    positions: dict[int, int] | None = None,
    single_predictions: Sequence[Sequence[Sequence[str]]] | None = None,
) -> dict[str, Any]:
    """The temporal mode of a fitted estimator on one split: memory chosen on the validation
    streams, test streams run in time order, scored like the single-frame predictions. For a
    method with link probabilities, the exponential filter is also run the same way
    (``run["alternatives"]["exponential"]``), to compare the two filters on one model.

    ``run["per_frame"]``: each test frame's Setti precision and recall (in stream order, streams of
    ``run["stream_lengths"]`` frames) for the single-frame ``single_predictions`` (of
    ``split.test``, in its order; default: the method run with memory 0) and the temporal mode,
    at both thresholds: what ``common.paired_bootstrap`` needs to say how sure their difference is.
    """
    scorer = FrameScorer(estimator)
    validation = split_streams(split.validation, positions)
    test_streams = split_streams(split.test, positions)
    ordered = [f for s in test_streams for f in s]
    val_scores = stream_scores(scorer, validation)
    test_scores = stream_scores(scorer, test_streams)
    single: list[Any]
    if single_predictions is None:
        single = list(run_streams(estimator, test_streams, 0.0, test_scores))
    else:
        by_frame = {id(f): p for f, p in zip(split.test, single_predictions)}
        single = [by_frame[id(f)] for f in ordered]
    truths = [f.groups for f in ordered]

    def one(kind: str | None) -> tuple[dict[str, Any], list[Any]]:
        memory, table = choose_memory(estimator, validation, filter_kind=kind, precomputed=val_scores)
        predictions = run_streams(estimator, test_streams, memory, test_scores, kind)
        return {**describe(memory, table, scorer, kind), "scores": score_predictions(ordered, predictions)}, predictions

    chosen, predictions = one(None)
    per_frame = {
        name: {
            mode: np.round(frame_precision_recall(truths, p, t), 6).tolist()
            for mode, p in (("single", single), ("temporal", predictions))
        }
        for name, t in THRESHOLDS.items()
    }
    out = {
        **chosen,
        "validation_streams": len(validation),
        "test_streams": len(test_streams),
        "stream_lengths": [len(s) for s in test_streams],
        "per_frame": per_frame,
    }
    if scorer.probabilistic:
        out["alternatives"] = {EXPONENTIAL: one(EXPONENTIAL)[0]}
    return out


def evaluate(
    method: str,
    frames: Sequence[Frame],
    protocol: str,
    params: dict[str, Any] | None = None,
    train_frames: Sequence[Frame] | None = None,
    seeds: int | None = None,
    progress: Callable[[str], None] | None = None,
    auxiliary: Sequence[Frame] = (),
    repeat: int = 1,
    temporal: bool = False,
) -> dict[str, Any]:
    """Evaluate ``method`` under ``protocol``.

    Args:
        method: a name known to ``methods.make_method``.
        frames: the annotated frames (``--data``); for ``cross`` these are the test frames.
        protocol: ``paper``, ``temporal``, ``folds5`` or ``cross``.
        params: method parameters (``--set``); unknown names raise ``ValueError`` before any fitting.
        train_frames: training frames for ``cross``.
        seeds: ``paper``: number of random splits (default 5). Other protocols: number of training
            seeds for methods with a ``seed`` parameter (default 1); ignored for deterministic methods.
        progress: called with a one-line message after each run.
        auxiliary: frames of other datasets added to every split's training part (never to its
            validation or test part), with the split's own training frames repeated ``repeat``
            times; see ``protocols.with_auxiliary_training``.
        temporal: also score the temporal mode of every fitted model (streams: one per sequence
            of ``frames`` / ``train_frames`` in file order, see ``temporal.streams``).
    """
    params = dict(params or {})
    probe = make_method(method, **params)  # fail early on unknown method or parameter
    if protocol != "cross" and train_frames:
        raise ValueError(f"--train is used only by --protocol cross (got --protocol {protocol})")
    if not frames:
        raise ValueError("no frames to evaluate")
    splits = make_splits(protocol, frames, train_frames, seeds=seeds or 5)
    if auxiliary or repeat != 1:
        splits = with_auxiliary_training(splits, auxiliary, repeat)
    runs_per_split: list[tuple[Split, dict[str, Any]]] = []
    has_seed = "seed" in probe.get_params()
    n_seeds = 1 if protocol == "paper" or not has_seed else max(1, seeds or 1)
    base_seed = int(probe.get_params().get("seed", 0) or 0) if has_seed else 0
    for index, split in enumerate(splits):
        for k in range(n_seeds):
            p = dict(params)
            if has_seed:  # paper: one training seed per random split; else k-th seed on a fixed split
                p["seed"] = base_seed + (index if protocol == "paper" else k)
            runs_per_split.append((split, p))
    positions = {id(f): i for i, f in enumerate(frames)}
    positions = _train_positions(positions, train_frames)
    runs = []
    for split, p in runs_per_split:
        run = run_split(method, p, split, temporal=temporal, positions=positions)
        if "seed" in p:
            run["seed"] = p["seed"]
        runs.append(run)
        if progress:
            s = run["scores"]
            t = run["temporal"]["scores"] if temporal else None
            progress(
                f"{method} {split.name}{' seed ' + str(p['seed']) if 'seed' in p else ''}: "
                f"F1@2/3 {s['T=2/3']['f1']:.3f}  F1@1 {s['T=1']['f1']:.3f}  ({run['fit_s']:.1f} s fit)"
                + (
                    f"  temporal (memory {run['temporal']['memory']:g}): F1@2/3 {t['T=2/3']['f1']:.3f}  F1@1 {t['T=1']['f1']:.3f}"
                    if t
                    else ""
                )
            )
    return {
        "method": method,
        "params": _jsonable(params),
        "protocol": protocol,
        "leaky": protocol in LEAKY_PROTOCOLS,
        "note": LEAKY_PROTOCOLS.get(protocol, ""),
        "n_frames": len(frames),
        "n_train_frames": len(train_frames or []),
        "n_auxiliary_frames": len(auxiliary),
        "repeat": repeat,
        "temporal": temporal,
        "runs": runs,
        "summary": summarise(runs),
        **({"temporal_summary": summarise([r["temporal"] for r in runs])} if temporal else {}),
        **({"temporal_difference": temporal_difference(runs)} if temporal else {}),
        **_alternatives_summary(runs),
    }


def temporal_difference(runs: Sequence[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Temporal minus single-frame F1 per threshold, the mean over ``runs`` (of ``run_split(...,
    temporal=True)``), with its 95 % paired block bootstrap interval over the test frames
    (``common.paired_bootstrap``)."""
    out = {}
    for name in THRESHOLDS:
        paired = [
            PairedRun(
                np.array(r["temporal"]["per_frame"][name]["single"], dtype=np.float64).reshape(-1, 2),
                np.array(r["temporal"]["per_frame"][name]["temporal"], dtype=np.float64).reshape(-1, 2),
                tuple(r["temporal"]["stream_lengths"]),
            )
            for r in runs
        ]
        out[name] = paired_difference(paired).as_dict()
    return out


def _alternatives_summary(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """``{"temporal_alternatives_summary": {kind: summary}}`` when the temporal runs carry other filters."""
    kinds = [set(r.get("temporal", {}).get("alternatives", {})) for r in runs]
    common = set.intersection(*kinds) if kinds else set()
    if not common:
        return {}
    return {
        "temporal_alternatives_summary": {k: summarise([r["temporal"]["alternatives"][k] for r in runs]) for k in sorted(common)}
    }


def _train_positions(positions: dict[int, int], train_frames: Sequence[Frame] | None) -> dict[int, int]:
    """``positions`` with the training file's frames after the data file's, one index apart, so a
    stream never runs from the end of one file into the start of the next."""
    base = len(positions) + 1
    for i, f in enumerate(train_frames or []):
        positions.setdefault(id(f), base + i)
    return positions


def summarise(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean and std (ddof = 1; 0 for one run) of each score over runs."""
    summary: dict[str, Any] = {"runs": len(runs)}
    for name in list(THRESHOLDS) + ["growl_compat"]:
        keys = SUMMARY_KEYS if name in THRESHOLDS else ("precision", "recall", "f1")
        summary[name] = {k: _mean_std([r["scores"][name][k] for r in runs]) for k in keys}
    return summary


def _mean_std(values: Sequence[float]) -> dict[str, float]:
    arr = np.asarray(values, dtype=np.float64)
    if arr.size == 0:
        return {"mean": math.nan, "std": math.nan}
    return {"mean": float(arr.mean()), "std": float(arr.std(ddof=1)) if arr.size > 1 else 0.0}


def _summary_rows(summary: dict[str, Any]) -> list[str]:
    """One line per threshold: P, R and F1 as mean ± std over runs."""
    rows = []
    for name in THRESHOLDS:
        cells = [f"{summary[name][k]['mean']:.3f} ± {summary[name][k]['std']:.3f}" for k in ("precision", "recall", "f1")]
        rows.append(f"{name:8} " + " ".join(f"{c:>15}" for c in cells))
    return rows


def format_table(result: dict[str, Any]) -> str:
    """A plain-text table of the summary (P, R, F1 at T = 2/3 and T = 1, mean ± std over runs)."""
    s = result["summary"]
    lines = [
        f"method {result['method']}  protocol {result['protocol']}  runs {s['runs']}"
        + (f"  params {result['params']}" if result["params"] else ""),
    ]
    if result["leaky"]:
        lines.append(f"WARNING: protocol '{result['protocol']}' is TEMPORALLY LEAKY ({result['note']})")
    lines.append(f"{'':8} {'P':>15} {'R':>15} {'F1':>15}")
    lines += _summary_rows(s)
    if result.get("temporal"):
        # (summary, per-run records, temporal minus single-frame difference): the default filter first
        modes = [(result["temporal_summary"], [r["temporal"] for r in result["runs"]], result.get("temporal_difference"))]
        for kind, summary in result.get("temporal_alternatives_summary", {}).items():
            modes.append((summary, [r["temporal"]["alternatives"][kind] for r in result["runs"]], None))
        for t, per_run, difference in modes:
            memories = ", ".join(f"{r['memory']:g}" for r in per_run)
            lines.append(
                f"temporal mode, {per_run[0]['filter']} filter, same models (memory chosen on validation per run: {memories}):"
            )
            lines += _summary_rows(t)
            if difference is not None:
                lines.append(
                    "temporal minus single-frame F1 (95 % paired block bootstrap interval over the test frames): "
                    + ", ".join(
                        f"{name} {d['difference']:+.3f} ({d['low']:+.3f} to {d['high']:+.3f})" for name, d in difference.items()
                    )
                )
    g = s["growl_compat"]
    lines.append(f"(GROWL-paper scorer, lenient, for comparison only: F1 {g['f1']['mean']:.3f} ± {g['f1']['std']:.3f})")
    for run in result["runs"]:
        sc = run["scores"]
        lines.append(
            f"  {run['split']:<10}{(' seed ' + str(run['seed'])) if 'seed' in run else '':<8} "
            f"train {run['n_train']:>4} val {run['n_validation']:>4} test {run['n_test']:>4}  "
            f"F1@2/3 {sc['T=2/3']['f1']:.3f}  F1@1 {sc['T=1']['f1']:.3f}  {run['model_id']}"
        )
    return "\n".join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)
