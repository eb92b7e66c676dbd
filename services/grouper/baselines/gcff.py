"""GCFF, Graph-Cuts for F-Formations (Setti, Russell, Bassetti, Cristani, PLoS One 2015), re-implemented in numpy.

The algorithm follows the public MATLAB/C++ code as described in docs/REFERENCES.md §2.1–2.3:

1. Each person i votes for an o-space centre at the focal point o_i = p_i + D (cos α_i, sin α_i),
   D = ``stride_cm``.
2. Every person starts as a candidate label; label l has centre c_l (first o_l, then the mean of its
   members' focal points).
3. Unary cost U(i, l) = ‖o_i − c_l‖² + V(i, l). The visibility term V charges a person standing
   behind another one as seen from the centre: among M_l = {k : ‖o_k − c_l‖² < MDL}, with
   r_k = ‖p_k − c_l‖ and cos_kj the cosine between p_k − c_l and p_j − c_l, every pair with
   r_k > r_j and cos_kj > 0.75 adds 100^(cos_kj · r_k / r_j) to U(k, l).
4. Energy E = Σ_i U(i, L_i) + MDL · (number of labels used); no pairwise term.
5. Minimised by α-expansion. With no pairwise term the graph cut separates per current label, so
   each move is solved exactly in closed form (§2.2): a label l either keeps paying MDL and loses
   the members that prefer α, or dies and moves all its members to α, whichever costs less. A move
   is accepted iff E does not increase; the solver stops after K consecutive moves with no strict
   decrease.
6. Centres are refitted and steps 3–5 repeated until the labelling is unchanged (at most 10 times).

Units matter: MDL is a squared length and the visibility penalty is absolute, so GCFF is not
unit-invariant. Parameters are in centimetres (``stride_cm``, ``mdl_cm2``) as the published settings
are; positions in metres are converted to cm internally.

``fit`` chooses stride and MDL by Setti F1 at T = 2/3 over a grid on the validation frames (or the
last contiguous 20 % of the training frames). ``preset`` selects a published per-dataset setting
instead and disables tuning.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from common.group_metric import TWO_THIRDS, score_frames
from common.scene import Frame, Group, groups_from_labels
from services.grouper.baselines.base import Baseline
from services.grouper.protocols import temporal_holdout

# Published GCFF settings, (stride cm, MDL cm²). settings_gc.mat of vrichter/group-assignment-datasets,
# plus values found in use elsewhere (docs/REFERENCES.md §2.3).
PRESETS: dict[str, tuple[float, float]] = {
    "cocktail_party": (70.0, 30000.0),
    "coffeebreak_seq1": (50.0, 8000.0),
    "coffeebreak_seq2": (20.0, 7000.0),
    "idiap_poster": (20.0, 2000.0),
    "adaptive_social_layers": (65.0, 8000.0),
    "conflab": (40.0, 6000.0),
}
STRIDE_GRID_CM = (20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0)
MDL_GRID_CM2 = (2000.0, 5000.0, 8000.0, 12000.0, 20000.0, 30000.0, 40000.0)

MAX_OUTER_ITER = 10
VISIBILITY_COS = 0.75
VISIBILITY_BASE = 100.0
COST_CAP = 1e15  # stands in for infinity so that sums and differences stay finite
M_TO_CM = 100.0


def focal_points(positions_cm: np.ndarray, angles: np.ndarray, stride_cm: float) -> np.ndarray:
    """o_i = p_i + D (cos α_i, sin α_i), shape (n, 2)."""
    return positions_cm + stride_cm * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def unary_costs(positions_cm: np.ndarray, focal: np.ndarray, centres: np.ndarray, mdl: float) -> np.ndarray:
    """U(i, l) = ‖o_i − c_l‖² + visibility penalty, shape (n, K), capped at ``COST_CAP``."""
    diff = focal[:, None, :] - centres[None, :, :]
    cost = np.einsum("nkd,nkd->nk", diff, diff)
    near = cost < mdl  # (n, K): membership of M_l
    for label in np.flatnonzero(near.any(axis=0)):
        members = np.flatnonzero(near[:, label])
        if members.size < 2:
            continue
        rel = positions_cm[members] - centres[label]
        r = np.sqrt(np.einsum("md,md->m", rel, rel))
        with np.errstate(divide="ignore", invalid="ignore"):
            # cos[k, j] and ratio[k, j] = r_k / r_j; r_j = 0 gives NaN/inf and is skipped
            cos = (rel @ rel.T) / (r[:, None] * r[None, :])
            ratio = r[:, None] / r[None, :]
            hides = (r[:, None] > r[None, :]) & (cos > VISIBILITY_COS) & np.isfinite(cos) & (r[None, :] > 0)
            exponent = np.where(hides, cos * ratio, 0.0)
            penalty = np.where(hides, np.power(VISIBILITY_BASE, np.minimum(exponent, 15.0)), 0.0)
        cost[members, label] += penalty.sum(axis=1)
    return np.minimum(cost, COST_CAP)


def _energy(unary: np.ndarray, labels: np.ndarray, mdl: float) -> float:
    used = np.count_nonzero(np.bincount(labels, minlength=unary.shape[1]))
    return float(unary[np.arange(labels.size), labels].sum() + mdl * used)


def expansion_move(unary: np.ndarray, labels: np.ndarray, alpha: int, mdl: float) -> np.ndarray:
    """The optimal α-expansion of ``labels`` (each person keeps its label or takes α), in closed form.

    With no pairwise term the cut splits per current label l ≠ α: keeping l costs
    MDL + Σ_{i∈S_l} min(U(i,l), U(i,α)) (the members that prefer α strictly leave), killing it costs
    Σ_{i∈S_l} U(i,α) (everyone leaves). The cheaper option wins; ties keep the label.
    """
    k = unary.shape[1]
    u_alpha = unary[:, alpha]
    u_own = unary[np.arange(labels.size), labels]
    keep = mdl + np.bincount(labels, weights=np.minimum(u_alpha, u_own), minlength=k)
    kill = np.bincount(labels, weights=u_alpha, minlength=k)
    move = (labels != alpha) & ((kill < keep)[labels] | (u_alpha < u_own))
    proposal = labels.copy()
    proposal[move] = alpha
    return proposal


def expansion_solve(unary: np.ndarray, labels: np.ndarray, mdl: float) -> np.ndarray:
    """Minimise Σ U(i, L_i) + MDL·|labels| by α-expansion, cycling α over all K labels.

    A move is accepted iff the energy does not increase; the solver stops after K consecutive moves
    without a strict decrease (GCFF ``fast_solve``).

    Args:
        unary: (n, K) costs. labels: (n,) start labelling, values in 0..K-1.
    Returns:
        (n,) labelling with energy no higher than the start.
    """
    k = unary.shape[1]
    labels = labels.copy()
    energy = _energy(unary, labels, mdl)
    stale = 0
    alpha = 0
    while stale < k:
        proposal = expansion_move(unary, labels, alpha, mdl)
        stale += 1
        if not np.array_equal(proposal, labels):
            new_energy = _energy(unary, proposal, mdl)
            if new_energy <= energy:
                if new_energy < energy:
                    stale = 0
                labels, energy = proposal, new_energy
        alpha = (alpha + 1) % k
    return labels


def gcff_labels(positions_m: np.ndarray, angles: np.ndarray, stride_cm: float, mdl_cm2: float) -> np.ndarray:
    """GCFF's labelling of one frame: (n,) int labels, people sharing a label form a group."""
    n = positions_m.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pos = np.asarray(positions_m, dtype=np.float64) * M_TO_CM
    focal = focal_points(pos, np.asarray(angles, dtype=np.float64), stride_cm)
    labels = np.arange(n)
    centres = focal.copy()
    for _ in range(MAX_OUTER_ITER):
        unary = unary_costs(pos, focal, centres, mdl_cm2)
        new = expansion_solve(unary, labels, mdl_cm2)
        _, new = np.unique(new, return_inverse=True)  # renumber 0..K'-1 in sorted order
        new = new.reshape(-1)
        k = int(new.max()) + 1
        centres = np.zeros((k, 2))
        np.add.at(centres, new, focal)
        centres /= np.bincount(new, minlength=k)[:, None]
        if new.size == labels.size and _same_partition(new, labels):
            labels = new
            break
        labels = new
    return labels


def _same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a[:, None] == a[None, :], b[:, None] == b[None, :]))


class GCFF(Baseline):
    """GCFF with stride ``stride_cm`` and MDL ``mdl_cm2``, or a published ``preset`` (which wins).

    ``fit`` sets ``stride_cm_`` and ``mdl_cm2_``: the preset's values, the parameters' own with
    ``tune=false``, else the grid search's choice. Unfitted, ``predict`` uses the preset or the
    parameters (a complete published setting), so a service can run GCFF without training.
    """

    name = "gcff"

    def __init__(self, stride_cm: float = 70.0, mdl_cm2: float = 30000.0, preset: str = "", tune: bool = True) -> None:
        self.stride_cm = stride_cm
        self.mdl_cm2 = mdl_cm2
        self.preset = preset
        self.tune = tune

    def check_params(self) -> None:
        if self.preset and self.preset not in PRESETS:
            raise ValueError(f"unknown gcff preset '{self.preset}' (known: {', '.join(sorted(PRESETS))})")

    def _given_setting(self) -> tuple[float, float]:
        """(stride cm, MDL cm²) of the preset when one is named, else of the parameters."""
        if self.preset:
            return PRESETS[self.preset]
        return float(self.stride_cm), float(self.mdl_cm2)

    def fit(self, frames: Sequence[Frame], validation: Sequence[Frame] | None = None) -> GCFF:
        """Grid-search stride and MDL by Setti F1 at T = 2/3 on validation frames (none with a preset
        or ``tune=false``, or when there is nothing to tune on)."""
        self.check_params()
        stride, mdl = self._given_setting()
        if self.tune and not self.preset:
            tune_on = list(validation) if validation else temporal_holdout(frames)[1]
            if tune_on:
                stride, mdl = grid_search(tune_on)
        self.stride_cm_, self.mdl_cm2_ = stride, mdl
        return self

    def setting(self) -> tuple[float, float]:
        """(stride cm, MDL cm²) that ``predict`` uses: the fitted one, else the given one."""
        if hasattr(self, "stride_cm_"):
            return self.stride_cm_, self.mdl_cm2_
        return self._given_setting()

    def model_settings(self) -> dict[str, Any]:
        stride, mdl = self.setting()
        out: dict[str, Any] = {"stride_cm": stride, "mdl_cm2": mdl}
        if self.preset:
            out["preset"] = self.preset
        return out

    def predict(self, frame: Frame) -> tuple[Group, ...]:
        stride, mdl = self.setting()
        labels = gcff_labels(frame.positions(), frame.orientations(), stride, mdl)
        return groups_from_labels(frame.ids, labels)


def grid_search(
    frames: Sequence[Frame],
    strides_cm: Sequence[float] = STRIDE_GRID_CM,
    mdls_cm2: Sequence[float] = MDL_GRID_CM2,
) -> tuple[float, float]:
    """The (stride, MDL) with the best Setti F1 at T = 2/3 on ``frames``; ties keep the first."""
    truths = [f.groups for f in frames]
    data = [(f.positions(), f.orientations(), f.ids) for f in frames]
    best: tuple[float, float, float] | None = None
    for stride, mdl in itertools.product(strides_cm, mdls_cm2):
        preds = [groups_from_labels(ids, gcff_labels(p, a, stride, mdl)) for p, a, ids in data]
        f1 = score_frames(truths, preds, TWO_THIRDS).f1
        if best is None or f1 > best[0]:
            best = (f1, float(stride), float(mdl))
    if best is None:
        raise ValueError("gcff grid search needs at least one stride and one MDL value")
    return best[1], best[2]
