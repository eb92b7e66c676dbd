"""Depth crops for the orientation network: sampling a box on a fixed grid, and the net input.

Crop modes: ``stretch`` resamples the box itself (each axis scaled on its own; the first bundled
model), ``aspect`` first grows the box to the crop's aspect ratio (both axes scaled alike). The
model's manifest records which one it was trained with.

One definition serves training (synthetic crops are ray-cast on exactly this grid) and inference
(real frames are sampled on it), so both see the same nearest-neighbour resampling.

Net input, 2 channels (distance-invariant, unlike a global standardisation):
* channel 0: ``clip((z - z_ref) / 0.5 m, -1.5, 1.5)`` inside the mask, 0 outside, where ``z_ref``
  is the median valid depth of the crop's central region (rows 15-60 %, columns 30-70 %: the
  torso, whatever the pose);
* channel 1: the mask = valid depth within +-0.5 m of ``z_ref`` (a depth segmentation of the
  person from background and occluders).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

CROP_SIZE = (126, 48)  # (height, width), as in Deep-Orientation's depth input
BAND_M = 0.5
CLIP = 1.5


CROP_MODES = ("stretch", "aspect")


def fit_aspect(box: Sequence[float], size: tuple[int, int] = CROP_SIZE) -> tuple[float, float, float, float]:
    """``box`` grown about its centre (wider or taller) to the crop's aspect ratio W/H, so that
    resampling scales both axes alike and a body's width (wide from the front, narrow in profile)
    survives the crop."""
    x0, y0, x1, y1 = (float(v) for v in box)
    h, w = size
    target = w / h
    bw, bh = x1 - x0, y1 - y0
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    if bw < target * bh:
        bw = target * bh
    else:
        bh = bw / target
    return (cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2)


def sample_grid(box: Sequence[float], size: tuple[int, int] = CROP_SIZE, mode: str = "stretch") -> tuple[np.ndarray, np.ndarray]:
    """Integer pixel columns (W,) and rows (H,) sampling ``box`` (x0, y0, x1, y1) at ``size``
    (``mode="aspect"``: after ``fit_aspect``); they may fall outside the image."""
    if mode not in CROP_MODES:
        raise ValueError(f"crop mode must be one of {CROP_MODES}, got {mode!r}")
    x0, y0, x1, y1 = (float(v) for v in box)
    if not (x1 > x0 and y1 > y0):
        raise ValueError(f"crop box must have positive size, got {tuple(box)}")
    if mode == "aspect":
        x0, y0, x1, y1 = fit_aspect((x0, y0, x1, y1), size)
    h, w = size
    us = np.floor(x0 + (np.arange(w) + 0.5) * (x1 - x0) / w).astype(np.int64)
    vs = np.floor(y0 + (np.arange(h) + 0.5) * (y1 - y0) / h).astype(np.int64)
    return us, vs


def crop_grid(
    box: Sequence[float], image_width: int, image_height: int, size: tuple[int, int] = CROP_SIZE
) -> tuple[np.ndarray, np.ndarray]:
    """``sample_grid`` in stretch mode, clipped to the image."""
    us, vs = sample_grid(box, size)
    return np.clip(us, 0, image_width - 1), np.clip(vs, 0, image_height - 1)


def crop_depth(
    depth_mm: np.ndarray, box: Sequence[float], size: tuple[int, int] = CROP_SIZE, mode: str = "stretch"
) -> np.ndarray:
    """The (H, W) uint16 nearest-neighbour crop of ``depth_mm`` inside ``box``; samples outside
    the image read 0 (no depth), as the sensor would give."""
    us, vs = sample_grid(box, size, mode)
    hh, ww = depth_mm.shape
    crop = depth_mm[np.clip(vs, 0, hh - 1)[:, None], np.clip(us, 0, ww - 1)[None, :]]
    outside = ((vs < 0) | (vs >= hh))[:, None] | ((us < 0) | (us >= ww))[None, :]
    if outside.any():
        crop = np.where(outside, 0, crop).astype(depth_mm.dtype)
    return crop


def reference_depth(z: np.ndarray) -> np.ndarray:
    """Median valid depth (metres) of each crop's central region; z (n, H, W), 0 = invalid."""
    n, h, w = z.shape
    core = z[:, int(0.15 * h) : int(0.6 * h), int(0.3 * w) : int(0.7 * w)].reshape(n, -1)
    core = np.where(core > 0, core, np.nan)
    with warnings.catch_warnings():  # an all-hole row is expected and handled below, not news for the log
        warnings.simplefilter("ignore", RuntimeWarning)
        ref = np.nanmedian(core, axis=1)
    # no valid core (rare: a hole over the torso): fall back to the whole crop
    missing = ~np.isfinite(ref)
    if missing.any():
        whole = np.where(z[missing] > 0, z[missing], np.nan).reshape(int(missing.sum()), -1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            ref[missing] = np.nanmedian(whole, axis=1)
    return np.nan_to_num(ref, nan=0.0)


def net_input(crops_mm: np.ndarray) -> np.ndarray:
    """uint16 crops (n, H, W) in mm -> float32 net input (n, 2, H, W)."""
    if crops_mm.ndim == 2:
        crops_mm = crops_mm[None]
    z = crops_mm.astype(np.float32) * np.float32(0.001)
    ref = reference_depth(z)[:, None, None].astype(np.float32)
    mask = (z > 0) & (np.abs(z - ref) < BAND_M) & (ref > 0)
    rel = np.clip((z - ref) / BAND_M, -CLIP, CLIP) * mask
    return np.stack([rel, mask.astype(np.float32)], axis=1).astype(np.float32)
