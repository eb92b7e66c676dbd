"""A Kinect-like depth sensor model applied to ideal depth.

* axial noise sigma(z) = 1.2 mm + 1.9 mm * (z - 0.4 m)^2 (Nguyen, Izadi & Lovell, 2012);
* millimetre quantisation, valid range 0.5 - 8 m (0 = no reading outside it);
* holes: half of the pixels on depth discontinuities > 0.15 m, a few elliptical blobs of
  missing data, and ~1 % salt dropouts.
"""

from __future__ import annotations

import numpy as np

MIN_RANGE_M = 0.5
MAX_RANGE_M = 8.0


def kinect_sigma_m(z: np.ndarray) -> np.ndarray:
    """Axial noise standard deviation in metres at depth ``z`` metres."""
    return 0.0012 + 0.0019 * (z - 0.4) ** 2


def apply_depth_sensor(
    depth_m: np.ndarray,
    rng: np.random.Generator,
    edge_drop: float = 0.5,
    blobs: tuple[int, int] = (0, 3),
    blob_max_frac: float = 0.06,
    salt: float = 0.01,
) -> np.ndarray:
    """Ideal depth (H, W) float metres (inf = nothing) -> uint16 millimetres with noise and holes."""
    h, w = depth_m.shape
    z = depth_m.astype(np.float32)
    finite = np.isfinite(z)
    z = np.where(finite, z, 0.0).astype(np.float32)
    noisy = z + rng.standard_normal((h, w), dtype=np.float32) * kinect_sigma_m(z).astype(np.float32)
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
