"""Drawing scenes and result summaries with OpenCV (the project already depends on it for perception).

Images are ``(H, W, 3)`` uint8 BGR arrays; ``write_png`` saves them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from common.scene import Frame, Group

WHITE = (255, 255, 255)
BLACK = (0, 0, 0)
GREY = (170, 170, 170)
# distinguishable BGR colours for groups (singletons are grey)
PALETTE = [
    (180, 119, 31),
    (14, 127, 255),
    (44, 160, 44),
    (40, 39, 214),
    (189, 103, 148),
    (75, 86, 140),
    (194, 119, 227),
    (34, 189, 188),
    (207, 190, 23),
    (127, 127, 127),
]
FONT = cv2.FONT_HERSHEY_SIMPLEX
# Hershey fonts draw ASCII only (anything else comes out as "?"), so labels are spelled out first
_ASCII = str.maketrans({"²": "2", "³": "3", "±": "+-", "→": "->", "θ": "theta", "°": " deg"})


def ascii_label(text: str) -> str:
    """``text`` as the Hershey fonts can draw it: known symbols spelled out, any other non-ASCII as '?'."""
    return text.translate(_ASCII).encode("ascii", "replace").decode("ascii")


def _colour_of(frame: Frame, groups: Sequence[Group], slots: Sequence[int] | None = None) -> dict[str, tuple[int, int, int]]:
    colours = dict.fromkeys(frame.ids, GREY)
    for k, g in enumerate(groups):
        slot = k if slots is None else slots[k]
        for pid in g:
            colours[pid] = PALETTE[slot % len(PALETTE)]
    return colours


def matched_slots(truth: Sequence[Group], predicted: Sequence[Group]) -> list[int]:
    """Palette slot per predicted group: the slot of the true group it overlaps most (each used once),
    so a correctly found group has the same colour in both panels; others get fresh slots."""
    pairs = sorted(((len(set(p) & set(t)), i, j) for i, p in enumerate(predicted) for j, t in enumerate(truth)), reverse=True)
    slots: dict[int, int] = {}
    used: set[int] = set()
    for overlap, i, j in pairs:
        if overlap and i not in slots and j not in used:
            slots[i] = j
            used.add(j)
    fresh = len(truth)
    out = []
    for i in range(len(predicted)):
        if i not in slots:
            slots[i] = fresh
            fresh += 1
        out.append(slots[i])
    return out


def draw_scene(
    frame: Frame,
    groups: Sequence[Group],
    probs: np.ndarray | None = None,
    size: int = 480,
    title: str = "",
    bounds: tuple[float, float, float, float] | None = None,
    slots: Sequence[int] | None = None,
) -> np.ndarray:
    """One top-down panel: arrows (position, facing), group colours, pair-probability edge shading.

    ``bounds`` = (xmin, ymin, xmax, ymax) in metres; default: the frame's people plus a margin.
    Drawn with +y up (the dataset's x-y plane seen from above).
    """
    img = np.full((size, size, 3), 255, np.uint8)
    pos = frame.positions()
    if bounds is None:
        lo = pos.min(axis=0) - 1.0 if len(pos) else np.zeros(2)
        hi = pos.max(axis=0) + 1.0 if len(pos) else np.ones(2)
    else:
        lo, hi = np.array(bounds[:2]), np.array(bounds[2:])
    span = float(max(hi - lo)) or 1.0
    margin = 30
    scale = (size - 2 * margin) / span

    def px(p: np.ndarray) -> tuple[int, int]:
        return int(round(margin + (p[0] - lo[0]) * scale)), int(round(size - margin - (p[1] - lo[1]) * scale))

    if probs is not None and len(pos) >= 2:
        n = len(pos)
        for i in range(n):
            for j in range(i + 1, n):
                p = float(probs[i, j])
                if p < 0.05:
                    continue
                shade = int(round(235 * (1.0 - p)))  # darker = more likely together
                cv2.line(img, px(pos[i]), px(pos[j]), (shade, shade, shade), 1 + int(p > 0.5), cv2.LINE_AA)
    colours = _colour_of(frame, groups, slots)
    arrow = 0.45 * scale
    for person, p in zip(frame.people, pos):
        c = px(p)
        tip = (int(round(c[0] + arrow * math.cos(person.theta))), int(round(c[1] - arrow * math.sin(person.theta))))
        cv2.circle(img, c, 7, colours[person.id], -1, cv2.LINE_AA)
        cv2.arrowedLine(img, c, tip, colours[person.id], 2, cv2.LINE_AA, tipLength=0.3)
        cv2.putText(img, person.id[-4:], (c[0] + 8, c[1] + 14), FONT, 0.35, BLACK, 1, cv2.LINE_AA)
    # scale bar: 1 m
    bar = int(round(scale))
    cv2.line(img, (margin, size - 12), (margin + bar, size - 12), BLACK, 2)
    cv2.putText(img, "1 m", (margin + bar + 5, size - 8), FONT, 0.4, BLACK, 1, cv2.LINE_AA)
    if title:
        cv2.putText(img, ascii_label(title), (10, 20), FONT, 0.5, BLACK, 1, cv2.LINE_AA)
    return img


def draw_frame_comparison(
    frame: Frame, predicted: Sequence[Group], probs: np.ndarray | None, title: str = "", size: int = 480
) -> np.ndarray:
    """Ground truth (left) beside prediction with pair-probability shading (right), same scale."""
    pos = frame.positions()
    lo = pos.min(axis=0) - 1.0 if len(pos) else np.zeros(2)
    hi = pos.max(axis=0) + 1.0 if len(pos) else np.ones(2)
    bounds = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    left = draw_scene(frame, frame.groups, None, size, "ground truth", bounds)
    right = draw_scene(
        frame,
        predicted,
        probs,
        size,
        "predicted" + (" + pair probabilities" if probs is not None else ""),
        bounds,
        matched_slots(frame.groups, predicted),
    )
    body = np.concatenate([left, np.full((size, 6, 3), 90, np.uint8), right], axis=1)
    head = np.full((30, body.shape[1], 3), 255, np.uint8)
    cv2.putText(head, ascii_label(title), (10, 21), FONT, 0.6, BLACK, 1, cv2.LINE_AA)
    return np.concatenate([head, body], axis=0)


def draw_summary(table: dict[str, dict[str, tuple[float, float]]], width: int = 1100) -> np.ndarray:
    """Grouped horizontal bars: one block per setting, one bar pair (T=2/3 solid, T=1 light) per method."""
    methods: list[str] = []
    for rows in table.values():
        for m in rows:
            if m not in methods:
                methods.append(m)
    colours = {m: PALETTE[k % len(PALETTE)] for k, m in enumerate(methods)}
    bar_h, gap, label_w, top = 9, 14, 330, 60
    block_h = len(methods) * (2 * bar_h + 4) + gap + 18
    height = top + len(table) * block_h + 40
    img = np.full((height, width, 3), 255, np.uint8)
    cv2.putText(
        img, "F1 (Setti) per setting and method: dark bar T=2/3, light bar T=1", (10, 25), FONT, 0.6, BLACK, 1, cv2.LINE_AA
    )
    plot_w = width - label_w - 60
    x0 = label_w
    for v in (0.0, 0.25, 0.5, 0.75, 1.0):
        x = int(x0 + v * plot_w)
        cv2.line(img, (x, top - 10), (x, height - 30), (225, 225, 225), 1)
        cv2.putText(img, f"{v:.2f}", (x - 14, height - 12), FONT, 0.4, BLACK, 1, cv2.LINE_AA)
    y = top
    for setting, rows in table.items():
        cv2.putText(img, ascii_label(setting), (10, y + 10), FONT, 0.5, BLACK, 1, cv2.LINE_AA)
        y += 18
        for m in methods:
            if m not in rows:
                y += 2 * bar_h + 4
                continue
            f23, f1 = rows[m]
            c = colours[m]
            light = tuple(int(255 - (255 - v) * 0.45) for v in c)
            cv2.putText(img, ascii_label(m), (30, y + bar_h + 3), FONT, 0.4, BLACK, 1, cv2.LINE_AA)
            cv2.rectangle(img, (x0, y), (int(x0 + f23 * plot_w), y + bar_h), c, -1)
            cv2.putText(img, f"{f23:.3f}", (int(x0 + f23 * plot_w) + 4, y + bar_h - 1), FONT, 0.35, BLACK, 1, cv2.LINE_AA)
            cv2.rectangle(img, (x0, y + bar_h), (int(x0 + f1 * plot_w), y + 2 * bar_h), light, -1)
            cv2.putText(
                img, f"{f1:.3f}", (int(x0 + f1 * plot_w) + 4, y + 2 * bar_h - 1), FONT, 0.35, (90, 90, 90), 1, cv2.LINE_AA
            )
            y += 2 * bar_h + 4
        y += gap
    return img


def write_png(path: str | Path, image: np.ndarray) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise ValueError(f"could not encode PNG for {path}")
    path.write_bytes(buf.tobytes())
