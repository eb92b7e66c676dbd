"""What GROWL sees of a frame: node and pair features built from observables only, padded into batches.

Nothing here reads ground-truth groups except ``FrameBatch.labels`` (the training target). The graph
the encoder aggregates over is the fully connected graph of the frame's people (or a radius graph),
computed from positions alone, the same way in training and at inference. ``encode`` pads frames
into dense batches (training); ``encode_sparse`` lists only nearby pairs (inference on large crowds),
with the same feature values.

Two node encodings:

- ``raw``: the paper's input, (x, y, theta) in room coordinates, unwrapped radians as stored
  (``raw-noori`` drops theta: the paper's GROWL-O ablation).
- ``invariant``: a constant node input; everything geometric enters as *relative* features of each
  ordered pair (i, j) expressed in i's egocentric frame (distance, bearing of j as seen by i, j's
  heading relative to i's). Rotating, translating or rescaling the room cannot change them (scale
  changes only the distance), so a model trained in one room transfers to another.

Pair features (``pair_dim``), used by the invariant encoder's messages and, when enabled, by the decoder:
``[d, cos b_ij, sin b_ij, cos b_ji, sin b_ji, cos(theta_j - theta_i), sin(theta_j - theta_i), effort,
f_0.5, f_1.0]`` where ``b_ij = bearing(i -> j) - theta_i``, effort is REFORM's rotation effort
``(|b_ij| + |b_ji|) / pi`` in [0, 2] and ``f_r`` is the distance between the two people's focal points
``p + r (cos theta, sin theta)`` (GCFF's o-space votes) r metres ahead of them. Distances are capped at
``DISTANCE_CAP``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from common.scene import Frame

NODE_ENCODINGS = ("raw", "raw-noori", "invariant")
FOCAL_RADII = (0.5, 1.0)  # metres ahead of each person (GCFF's stride range)
PAIR_DIM = 8 + len(FOCAL_RADII)
DISTANCE_CAP = 6.0  # metres


def node_dim(encoding: str) -> int:
    """Width of the node input for ``encoding``."""
    return {"raw": 3, "raw-noori": 2, "invariant": 1}[_check(encoding)]


def _check(encoding: str) -> str:
    if encoding not in NODE_ENCODINGS:
        raise ValueError(f"unknown node encoding '{encoding}' (known: {', '.join(NODE_ENCODINGS)})")
    return encoding


@dataclass
class FrameBatch:
    """Frames padded to a common size ``N``.

    Attributes:
        nodes: node inputs, ``(B, N, F)`` float32.
        pairs: ordered-pair features, ``(B, N, N, PAIR_DIM)`` float32 (zeros on padding and diagonal).
        mask: real people, ``(B, N)`` bool.
        adjacency: message-passing graph, ``(B, N, N)`` float32, 1 for j != i both real (and within
            the radius, if one is set).
        labels: same-group targets ``(B, N, N)`` float32, or ``None`` at inference.
    """

    nodes: torch.Tensor
    pairs: torch.Tensor
    mask: torch.Tensor
    adjacency: torch.Tensor
    labels: torch.Tensor | None = None

    @property
    def pair_mask(self) -> torch.Tensor:
        """Pairs that count, ``(B, N, N)`` bool: both people real, i != j."""
        m = self.mask[:, :, None] & self.mask[:, None, :]
        eye = torch.eye(m.shape[1], dtype=torch.bool)
        return m & ~eye


def frame_arrays(frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(n, 2)`` and facing directions ``(n,)`` of a frame, float64."""
    return frame.positions(), frame.orientations()


def pair_features(pos: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Egocentric ordered-pair features, ``(n, n, PAIR_DIM)`` float32 (diagonal zero).

    Distances are capped at ``DISTANCE_CAP`` metres: beyond a few metres nobody converses, and an
    uncapped input would ask the network to extrapolate to the far pairs of a large hall.
    """
    n = len(pos)
    out = _pair_columns(pos, theta, (slice(None), None), (None, slice(None)), (n, n))
    out[np.arange(n), np.arange(n)] = 0.0
    return out


def pair_features_at(pos: np.ndarray, theta: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """The rows ``pair_features(pos, theta)[i, j]`` for index lists ``i``, ``j`` (``(P,)``, i != j),
    ``(P, PAIR_DIM)`` float32, without computing the other pairs (same arithmetic, same values)."""
    return _pair_columns(pos, theta, np.asarray(i), np.asarray(j), (len(i),))


def _pair_columns(pos: np.ndarray, theta: np.ndarray, gi, gj, shape: tuple[int, ...]) -> np.ndarray:
    """The pair-feature kernel shared by the dense and the index-list form: ``x[gi]`` is i's value
    and ``x[gj]`` j's, broadcast to ``shape`` (``(n, n)`` via ``[:, None]``/``[None, :]``, or ``(P,)``
    via index lists). One code path, so both forms give identical numbers."""
    pos = np.asarray(pos, dtype=np.float32)
    theta = np.asarray(theta, dtype=np.float32)
    x, y = pos[:, 0], pos[:, 1]
    c, s = np.cos(theta), np.sin(theta)
    ci, si, cj, sj = c[gi], s[gi], c[gj], s[gj]
    dx = x[gj] - x[gi]  # i -> j
    dy = y[gj] - y[gi]
    dist = np.sqrt(dx * dx + dy * dy)
    inv = 1.0 / np.maximum(dist, np.float32(1e-6))
    # j as seen from i: the unit vector i -> j in i's frame; i as seen from j: j -> i in j's frame
    cos_ij = (dx * ci + dy * si) * inv
    sin_ij = (dy * ci - dx * si) * inv
    cos_ji = -(dx * cj + dy * sj) * inv
    sin_ji = -(dy * cj - dx * sj) * inv
    cos_rel = ci * cj + si * sj  # cos(theta_j - theta_i)
    sin_rel = ci * sj - si * cj
    # |wrap(a)| = arccos(cos a): REFORM's effort without explicit wrapping
    effort = (np.arccos(np.clip(cos_ij, -1.0, 1.0)) + np.arccos(np.clip(cos_ji, -1.0, 1.0))) / np.float32(math.pi)
    out = np.empty(shape + (PAIR_DIM,), dtype=np.float32)
    out[..., 0] = np.minimum(dist, DISTANCE_CAP)
    out[..., 1], out[..., 2], out[..., 3], out[..., 4] = cos_ij, sin_ij, cos_ji, sin_ji
    out[..., 5], out[..., 6] = cos_rel, sin_rel
    out[..., 7] = effort
    for k, r in enumerate(FOCAL_RADII):
        # where each person's attention lands (GCFF's o-space candidate), r metres ahead
        fx, fy = x + np.float32(r) * c, y + np.float32(r) * s
        fdx, fdy = fx[gj] - fx[gi], fy[gj] - fy[gi]
        out[..., 8 + k] = np.minimum(np.sqrt(fdx * fdx + fdy * fdy), DISTANCE_CAP)
    return out


def node_features(pos: np.ndarray, theta: np.ndarray, encoding: str) -> np.ndarray:
    """Node inputs ``(n, node_dim(encoding))`` float32."""
    _check(encoding)
    if encoding == "raw":
        return np.concatenate([pos, theta[:, None]], axis=1).astype(np.float32)
    if encoding == "raw-noori":
        return pos.astype(np.float32)
    return np.ones((len(pos), 1), dtype=np.float32)


def encode(
    scenes: Sequence[tuple[np.ndarray, np.ndarray]],
    encoding: str,
    radius: float | None = None,
    labels: Sequence[np.ndarray] | None = None,
) -> FrameBatch:
    """Pad ``scenes`` (each ``(pos (n,2), theta (n,))``) into one ``FrameBatch``.

    ``labels``, if given, are the ``(n, n)`` bool same-group matrices of the scenes (training only).
    """
    b = len(scenes)
    n_max = max([len(p) for p, _ in scenes] + [1])
    f = node_dim(encoding)
    nodes = np.zeros((b, n_max, f), np.float32)
    pairs = np.zeros((b, n_max, n_max, PAIR_DIM), np.float32)
    mask = np.zeros((b, n_max), bool)
    adjacency = np.zeros((b, n_max, n_max), np.float32)
    lab = np.zeros((b, n_max, n_max), np.float32) if labels is not None else None
    for k, (pos, theta) in enumerate(scenes):
        n = len(pos)
        if n == 0:
            continue
        nodes[k, :n] = node_features(pos, theta, encoding)
        pf = pair_features(pos, theta)
        pairs[k, :n, :n] = pf
        mask[k, :n] = True
        adj = np.ones((n, n), np.float32)
        np.fill_diagonal(adj, 0.0)
        if radius is not None:
            adj *= (pf[..., 0] <= radius).astype(np.float32)
        adjacency[k, :n, :n] = adj
        if lab is not None and labels is not None:  # lab exists exactly when labels were given
            lab[k, :n, :n] = labels[k]
    return FrameBatch(
        torch.from_numpy(nodes),
        torch.from_numpy(pairs),
        torch.from_numpy(mask),
        torch.from_numpy(adjacency),
        None if lab is None else torch.from_numpy(lab),
    )


@dataclass
class SparseBatch:
    """Frames stacked into one disjoint graph with explicit pair lists (inference on large crowds).

    Only *candidate* ordered pairs (i, j), i != j, whose distance is at most the cut-off are listed;
    frame ``k``'s people are rows ``node_offsets[k]:node_offsets[k + 1]`` and its pairs
    ``pair_offsets[k]:pair_offsets[k + 1]``, first every (i, j) with i < j, then the same pairs
    swapped, so ``reverse`` pairs them up.

    Attributes:
        nodes: node inputs of all frames, ``(V, F)`` float32.
        pairs: candidate pair features, ``(P, PAIR_DIM)`` float32.
        pair_index: global node indices ``(2, P)`` int64, row 0 = i, row 1 = j.
        reverse: index of (j, i) for each pair, ``(P,)`` int64.
        edges: the candidates that are message-passing edges (within the radius), ``(E,)`` int64
            indices into the pair list; i (row 0) receives from j.
        node_offsets, pair_offsets: ``(B + 1,)`` numpy int64.
        triplets: the third people of each candidate pair (``TripletIndex``), when asked for.
    """

    nodes: torch.Tensor
    pairs: torch.Tensor
    pair_index: torch.Tensor
    reverse: torch.Tensor
    edges: torch.Tensor
    node_offsets: np.ndarray
    pair_offsets: np.ndarray
    triplets: TripletIndex | None = None


@dataclass
class TripletIndex:
    """For each candidate pair (i, j), every third person k within the radius of both i and j (the
    dense ``TripletContext`` rule). (i, k) and (j, k) are then message edges, so already candidates.

    Attributes:
        pair: candidate pair of each triplet, ``(T,)`` int64 index into the pair list.
        ik, jk: positions of (i, k) and (j, k) in the pair list, ``(T,)`` int64.
    """

    pair: torch.Tensor
    ik: torch.Tensor
    jk: torch.Tensor


def third_people(ii: np.ndarray, jj: np.ndarray, within: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The triplets of one frame's ordered pair list ``(ii[q], jj[q])`` whose message edges are
    ``within`` (``(Q,)`` bool): for every person k and every two of k's neighbours i != j, the pair
    (i, j) and its third person k. Returns positions in the pair list of (i, j), (i, k) and (j, k),
    each ``(T,)`` int64, for pairs (i, j) that are in the list.

    Built per k from k's neighbour block (``sum_k deg(k)^2`` work) rather than by testing every
    person against every pair (``n * Q``), which dominated encoding at 200 people.
    """
    edge = np.flatnonzero(within)
    order = np.argsort(jj[edge], kind="stable")
    edge = edge[order]  # (i, k) edges grouped by k
    ks, near_k = jj[edge], ii[edge]
    degree = np.bincount(ks, minlength=n)
    start = np.cumsum(degree) - degree
    reps = degree[ks]
    u = np.repeat(np.arange(len(edge)), reps)
    v = start[ks[u]] + (np.arange(len(u)) - np.repeat(np.cumsum(reps) - reps, reps))
    keep = u != v
    u, v = u[keep], v[keep]
    slot = np.full((n, n), -1, np.int64)
    slot[ii, jj] = np.arange(len(ii))
    pair = slot[near_k[u], near_k[v]]
    listed = pair >= 0  # (i, j) is at most two radii apart, inside the cut-off, but rounding may differ
    return pair[listed], edge[u[listed]], edge[v[listed]]


def candidate_pairs(pos: np.ndarray, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """Unordered pairs ``i < j`` at most ``cutoff`` metres apart, as two ``(P,)`` int64 arrays in
    row-major order."""
    pos = np.asarray(pos, dtype=np.float32)
    dx = pos[None, :, 0] - pos[:, None, 0]
    dy = pos[None, :, 1] - pos[:, None, 1]
    near = np.triu(dx * dx + dy * dy <= np.float32(cutoff) ** 2, 1)
    i, j = np.nonzero(near)
    return i.astype(np.int64), j.astype(np.int64)


def encode_sparse(
    scenes: Sequence[tuple[np.ndarray, np.ndarray]], encoding: str, radius: float, cutoff: float, triplets: bool = False
) -> SparseBatch:
    """``scenes`` as one ``SparseBatch``: candidate pairs within ``cutoff`` metres, message edges
    within ``radius`` (the same ``pairs[..., 0] <= radius`` rule as ``encode``, so the encoder sees
    exactly the dense batch's graph), and with ``triplets`` each pair's third people. Needs
    ``radius <= cutoff`` and ``radius < DISTANCE_CAP``."""
    if not (radius <= cutoff and radius < DISTANCE_CAP):
        raise ValueError(f"sparse encoding needs radius <= cutoff and radius < {DISTANCE_CAP} (got {radius}, {cutoff})")
    nodes, feats, gi, gj, rev = [], [], [], [], []
    t_pair, t_ik, t_jk = [], [], []
    node_offsets, pair_offsets = [0], [0]
    for pos, theta in scenes:
        n = len(pos)
        nodes.append(node_features(pos, theta, encoding))
        i, j = candidate_pairs(pos, cutoff)
        ii, jj = np.concatenate([i, j]), np.concatenate([j, i])
        feats.append(pair_features_at(pos, theta, ii, jj))
        if triplets:
            pair, ik, jk = third_people(ii, jj, feats[-1][:, 0] <= radius, n)
            t_pair.append(pair_offsets[-1] + pair)
            t_ik.append(pair_offsets[-1] + ik)
            t_jk.append(pair_offsets[-1] + jk)
        base, h = node_offsets[-1], len(i)
        gi.append(ii + base)
        gj.append(jj + base)
        start = pair_offsets[-1]
        rev.append(start + np.concatenate([np.arange(h, 2 * h), np.arange(h)]))
        node_offsets.append(base + n)
        pair_offsets.append(start + 2 * h)
    f = node_dim(encoding)
    pairs = np.concatenate(feats) if feats else np.zeros((0, PAIR_DIM), np.float32)
    edges = np.flatnonzero(pairs[:, 0] <= radius)
    return SparseBatch(
        torch.from_numpy(np.concatenate(nodes) if nodes else np.zeros((0, f), np.float32)),
        torch.from_numpy(pairs),
        torch.from_numpy(np.stack([np.concatenate(gi), np.concatenate(gj)]) if gi else np.zeros((2, 0), np.int64)),
        torch.from_numpy(np.concatenate(rev) if rev else np.zeros(0, np.int64)),
        torch.from_numpy(edges),
        np.asarray(node_offsets, dtype=np.int64),
        np.asarray(pair_offsets, dtype=np.int64),
        _triplet_index(t_pair, t_ik, t_jk) if triplets else None,
    )


def _triplet_index(pair: list, ik: list, jk: list) -> TripletIndex:
    def cat(parts: list) -> torch.Tensor:
        return torch.from_numpy(np.concatenate(parts) if parts else np.zeros(0, np.int64))

    return TripletIndex(cat(pair), cat(ik), cat(jk))


def augment(pos: np.ndarray, theta: np.ndarray, rng: np.random.Generator, strength: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A random rigid re-placement of a scene: rotation, translation, reflection, small scale and
    orientation jitter. A conversational group means the same thing anywhere in any room.

    ``strength`` scales the jitter (scale +-10 %, orientation sigma 0.1 rad at 1.0).
    """
    a = rng.uniform(-math.pi, math.pi)
    c, s = math.cos(a), math.sin(a)
    rot = np.array([[c, -s], [s, c]])
    centre = pos.mean(axis=0) if len(pos) else np.zeros(2)
    p = (pos - centre) @ rot.T
    t = theta + a
    if rng.random() < 0.5:  # reflection about the x axis
        p = p * np.array([1.0, -1.0])
        t = -t
    p = p * (1.0 + strength * rng.uniform(-0.1, 0.1))
    p = p + rng.uniform(-5.0, 5.0, size=2)
    t = t + strength * rng.normal(0.0, 0.1, size=t.shape)
    return p, t
