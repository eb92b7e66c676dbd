"""A Kinect-like depth sensor model applied to ideal depth.

* axial noise sigma(z) = 1.2 mm + 1.9 mm * (z - 0.4 m)^2 (Nguyen, Izadi & Lovell, 2012);
* millimetre quantisation, valid range 0.5 - 8 m (0 = no reading outside it);
* holes: half of the pixels on depth discontinuities > 0.15 m, a few elliptical blobs of
  missing data, and ~1 % salt dropouts.

Options that default to off (the orientation training crops randomise them, to cover sensors
other than the structured-light Kinect, e.g. time-of-flight ones): a noise scale, dropouts of
surfaces seen at grazing incidence (low returned signal: floors far away, silhouette rims) and
mixed ("flying") pixels on discontinuities, whose depth lies between foreground and background.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np

# depth in metres: an image, or one distance (the detector sizes its dilation from a scalar)
_Depth = TypeVar("_Depth", np.ndarray, float)

MIN_RANGE_M = 0.5
MAX_RANGE_M = 8.0


def kinect_sigma_m(z: _Depth) -> _Depth:
    """Axial noise standard deviation in metres at depth ``z`` metres."""
    return 0.0012 + 0.0019 * (z - 0.4) ** 2


def apply_depth_sensor(
    depth_m: np.ndarray,
    rng: np.random.Generator,
    edge_drop: float = 0.5,
    blobs: tuple[int, int] = (0, 3),
    blob_max_frac: float = 0.06,
    salt: float = 0.01,
    noise_scale: float = 1.0,
    shade: np.ndarray | None = None,
    grazing_drop: float = 0.0,
    mixed_edges: float = 0.0,
) -> np.ndarray:
    """Ideal depth (H, W) float metres (inf = nothing) -> uint16 millimetres with noise and holes.

    ``noise_scale`` multiplies the axial noise; ``grazing_drop`` (with ``shade``, the |cosine| of
    the incidence angle per pixel, as ``RayHits.shade``) drops a pixel with probability
    ``grazing_drop * (1 - shade)^2``; ``mixed_edges`` is the fraction of discontinuity pixels
    that read a random blend of the nearest and farthest depth around them."""
    h, w = depth_m.shape
    z = depth_m.astype(np.float32)
    finite = np.isfinite(z)
    z = np.where(finite, z, 0.0).astype(np.float32)
    sigma = kinect_sigma_m(z).astype(np.float32)
    if noise_scale != 1.0:
        sigma *= np.float32(noise_scale)
    noisy = z + rng.standard_normal((h, w), dtype=np.float32) * sigma
    valid = finite & (z >= MIN_RANGE_M) & (z <= MAX_RANGE_M)

    # discontinuities: Kinect loses many pixels along silhouettes
    zz = np.where(finite, z, 20.0)
    jump = np.zeros((h, w), bool)
    dx = np.abs(np.diff(zz, axis=1)) > 0.15
    dy = np.abs(np.diff(zz, axis=0)) > 0.15
    jump[:, 1:] |= dx
    jump[:, :-1] |= dx
    jump[1:, :] |= dy
    jump[:-1, :] |= dy
    drop = jump & (rng.random((h, w), dtype=np.float32) < edge_drop)
    drop |= rng.random((h, w), dtype=np.float32) < salt
    if mixed_edges > 0:
        near = _neighbourhood(zz, np.minimum)
        far = _neighbourhood(zz, np.maximum)
        mix = jump & (rng.random((h, w), dtype=np.float32) < mixed_edges)
        blend = near + rng.random((h, w), dtype=np.float32) * (np.minimum(far, MAX_RANGE_M) - near)
        noisy = np.where(mix, blend, noisy)
        valid |= mix & (blend >= MIN_RANGE_M) & (blend <= MAX_RANGE_M)
    if grazing_drop > 0 and shade is not None:
        p_drop = grazing_drop * (1.0 - np.clip(shade.astype(np.float32), 0.0, 1.0)) ** 2
        drop |= rng.random((h, w), dtype=np.float32) < p_drop

    n_blobs = int(rng.integers(blobs[0], blobs[1] + 1))
    if n_blobs:
        area = h * w
        for _ in range(n_blobs):
            frac = rng.uniform(0.002, blob_max_frac)
            ry = np.sqrt(frac * area / np.pi) * rng.uniform(0.6, 1.6)
            rx = frac * area / (np.pi * ry)
            cy, cx = rng.uniform(0, h), rng.uniform(0, w)
            y0, y1 = max(0, int(cy - ry)), min(h, int(cy + ry) + 1)
            x0, x1 = max(0, int(cx - rx)), min(w, int(cx + rx) + 1)
            if y1 <= y0 or x1 <= x0:
                continue
            yy = (np.arange(y0, y1)[:, None] - cy) / ry
            xx = (np.arange(x0, x1)[None, :] - cx) / rx
            drop[y0:y1, x0:x1] |= yy * yy + xx * xx <= 1.0

    valid &= ~drop
    mm = np.where(valid, np.rint(noisy * 1000.0), 0.0)
    return np.clip(mm, 0, 65535).astype(np.uint16)


def _neighbourhood(z: np.ndarray, reduce) -> np.ndarray:
    """``reduce`` (np.minimum / np.maximum) of each pixel's 3x3 neighbourhood (edges replicated)."""
    pad = np.pad(z, 1, mode="edge")
    h, w = z.shape
    out = z.copy()
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            out = reduce(out, pad[dy : dy + h, dx : dx + w])
    return out
