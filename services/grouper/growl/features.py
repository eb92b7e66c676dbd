"""What GROWL sees of a frame: node and pair features built from observables only, padded into batches.

Nothing here reads ground-truth groups except ``FrameBatch.labels`` (the training target). The graph
the encoder aggregates over is the fully connected graph of the frame's people (or a radius graph),
computed from positions alone, the same way in training and at inference.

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
``p + r (cos theta, sin theta)`` (GCFF's o-space votes) r metres ahead of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch

from common.scene import Frame

NODE_ENCODINGS = ("raw", "raw-noori", "invariant")
FOCAL_RADII = (0.5, 1.0)  # metres ahead of each person (GCFF's stride range)
PAIR_DIM = 8 + len(FOCAL_RADII)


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
    """Egocentric ordered-pair features, ``(n, n, PAIR_DIM)`` float32 (diagonal zero)."""
    n = len(pos)
    delta = pos[None, :, :] - pos[:, None, :]  # (n, n, 2): i -> j
    dist = np.sqrt((delta**2).sum(-1))
    bearing = np.arctan2(delta[..., 1], delta[..., 0])  # absolute bearing i -> j
    b_ij = bearing - theta[:, None]  # j as seen from i
    b_ji = (bearing.T - theta[None, :])  # (i, j) entry: bearing(j -> i) - theta_j
    rel = theta[None, :] - theta[:, None]  # theta_j - theta_i
    wrap = lambda a: (a + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    effort = (np.abs(wrap(b_ij)) + np.abs(wrap(b_ji))) / math.pi
    columns = [dist, np.cos(b_ij), np.sin(b_ij), np.cos(b_ji), np.sin(b_ji), np.cos(rel), np.sin(rel), effort]
    heading = np.stack([np.cos(theta), np.sin(theta)], axis=-1)  # (n, 2)
    for r in FOCAL_RADII:
        focal = pos + r * heading  # where each person's attention lands (GCFF's o-space candidate)
        columns.append(np.sqrt(((focal[None, :, :] - focal[:, None, :]) ** 2).sum(-1)))
    out = np.stack(columns, axis=-1)
    out[np.arange(n), np.arange(n)] = 0.0
    return out.astype(np.float32)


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
        if lab is not None:
            lab[k, :n, :n] = labels[k]
    return FrameBatch(
        torch.from_numpy(nodes),
        torch.from_numpy(pairs),
        torch.from_numpy(mask),
        torch.from_numpy(adjacency),
        None if lab is None else torch.from_numpy(lab),
    )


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

