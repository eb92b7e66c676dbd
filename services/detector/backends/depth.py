"""``depth`` backend: people as blobs on a floor occupancy grid built from depth and the camera pose.

1. Back-project every ``stride``-th valid depth pixel to the robot frame (known height and pitch).
2. Mark floor cells (``cell_m``) holding points in the body band (torso to head height:
   ``band_m``); low furniture and the floor never enter it, walls are removed by their height.
3. 8-connected components of the (lightly closed) occupancy grid are candidates; keep those with
   enough points, a plausible top height and a person-sized footprint. A footprint too wide for
   one person is split at its head tops, where the height profile dips between two heads (two
   people shoulder to shoulder; a shoulder or a raised arm next to one head is no second head).
4. Pieces of one person that a nearer object or a hole in the depth cuts apart (seen on both sides
   of it) are joined when the columns between them show no background and together they are no
   wider than one person at their depth.
5. The image box spans the pixels of the blob's points from the floor up, and reaches down to
   where the floor position projects (the feet, often lost to depth holes). A box narrower than a
   partly hidden person, ending at a nearer object or a depth dropout, is widened on that side.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache
from typing import Any

import cv2
import numpy as np

from common.camera import CameraModel
from common.detection import Detection
from common.synthetic.sensor import kinect_sigma_m
from services.detector.backends.base import DetectorBackend, TruthBoxes, check_image, clip_box


@lru_cache(maxsize=8)
def _rays(camera: CameraModel, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Robot-frame ray directions (per unit depth) for the subsampled pixel grid, plus u, v."""
    vs, us = np.mgrid[stride // 2 : camera.height : stride, stride // 2 : camera.width : stride]
    xn = (us - camera.cx) / camera.fx
    yn = (vs - camera.cy) / camera.fy
    r = camera.rotation
    rx = (r[0, 0] * xn + r[0, 1] * yn + r[0, 2]).astype(np.float32)
    ry = (r[1, 0] * xn + r[1, 1] * yn + r[1, 2]).astype(np.float32)
    rz = (r[2, 0] * xn + r[2, 1] * yn + r[2, 2]).astype(np.float32)
    return rx, ry, rz, us.astype(np.int32), vs.astype(np.int32)


class DepthBlobDetector(DetectorBackend):
    """Floor-grid blob detector.

    Args:
        stride: use every ``stride``-th pixel in each direction (2 = a quarter of the points).
        cell_m: floor grid cell size, metres.
        band_m: (low, high) heights of the points that mark occupancy (torso to head).
        min_top_m, max_top_m: accepted range for a blob's top height (98th percentile).
        max_footprint_m: accepted largest extent of a blob on the floor.
        min_points_1m: minimum band pixels for a person at 1 m; scales with 1/distance^2.
        min_band_px: minimum band pixels at any distance (full-resolution pixel units).
        min_visible_px: minimum pixels of the whole blob (every height, full-resolution units): a
            person hidden but for a head or a shoulder is no visible person (the synthetic truth
            labels people with >= 800 unoccluded pixels; 450 was chosen on demo seeds 100-107).
        split_width_m: blobs wider than this are split at their head tops.
        split_dip_m: a second head top counts only if the height falls this far below the lower
            of the two tops somewhere between them (0 = no such test).
        max_range_m: ignore points farther than this.
        merge_occluded: join pieces of one person split by an occluder or a depth hole.
        person_width_m: the widest a joined person may be, metres at its depth.
        merge_depth_m: pieces to join lie within this camera depth of each other; the gap between
            them counts as background where it reads farther than this behind them.
        max_gap_background: the largest fraction of background pixels in the gap that still joins.
        widen_width_m: boxes narrower than this (metres at their depth) that end at a nearer object
            or a depth dropout are widened to it on that side (0 = never; 0.35 chosen on demo seeds
            100-107).
    """

    name = "depth"

    def __init__(
        self,
        stride: int = 2,
        cell_m: float = 0.05,
        band_m: tuple[float, float] = (0.95, 2.2),
        min_top_m: float = 1.2,
        max_top_m: float = 2.2,
        max_footprint_m: float = 1.0,
        min_points_1m: float = 1000.0,
        min_band_px: float = 200.0,
        max_range_m: float = 8.0,
        split_width_m: float = 0.7,
        merge_occluded: bool = True,
        person_width_m: float = 0.75,
        merge_depth_m: float = 0.3,
        max_gap_background: float = 0.1,
        split_dip_m: float = 0.1,
        widen_width_m: float = 0.35,
        min_visible_px: float = 450.0,
    ) -> None:
        if stride < 1 or cell_m <= 0 or band_m[0] >= band_m[1]:
            raise ValueError(f"depth detector: bad stride/cell/band ({stride}, {cell_m}, {band_m})")
        self.stride = int(stride)
        self.cell_m = float(cell_m)
        self.band_m = (float(band_m[0]), float(band_m[1]))
        self.min_top_m = float(min_top_m)
        self.max_top_m = float(max_top_m)
        self.max_footprint_m = float(max_footprint_m)
        self.min_points_1m = float(min_points_1m)
        self.min_band_px = float(min_band_px)
        self.max_range_m = float(max_range_m)
        self.split_width_m = float(split_width_m)
        self.merge_occluded = bool(merge_occluded)
        self.person_width_m = float(person_width_m)
        self.merge_depth_m = float(merge_depth_m)
        self.max_gap_background = float(max_gap_background)
        self.split_dip_m = float(split_dip_m)
        self.widen_width_m = float(widen_width_m)
        self.min_visible_px = float(min_visible_px)

    def describe(self) -> dict[str, Any]:
        return {
            "backend": self.name,
            "stride": self.stride,
            "cell_m": self.cell_m,
            "band_m": list(self.band_m),
            "top_m": [self.min_top_m, self.max_top_m],
            "max_footprint_m": self.max_footprint_m,
            "min_band_px": self.min_band_px,
            "min_visible_px": self.min_visible_px,
            "split_dip_m": self.split_dip_m,
            "widen_width_m": self.widen_width_m,
            "merge_occluded": self.merge_occluded,
            "person_width_m": self.person_width_m,
        }

    def detect(
        self, rgb: np.ndarray | None, depth_mm: np.ndarray | None, camera: CameraModel, truth_boxes: TruthBoxes = None
    ) -> list[Detection]:
        depth_mm = check_image("depth", depth_mm, camera, None, np.uint16)
        s = self.stride
        rx, ry, rz, us, vs = _rays(camera, s)
        z = depth_mm[s // 2 :: s, s // 2 :: s].astype(np.float32) * np.float32(0.001)
        valid = (z > 0) & (z < self.max_range_m)
        zv = z[valid]
        X = zv * rx[valid]
        Y = zv * ry[valid]
        Z = np.float32(camera.height_m) + zv * rz[valid]
        u = us[valid]
        v = vs[valid]

        # floor grid covering the field of view, never wider than the range on either side: a
        # tiny focal length (a wide or bogus camera model) would otherwise make the lateral extent,
        # and with it the grid, unbounded (fx=5e-324 overflowed; fx=1e-9 asked for terabytes)
        cell = self.cell_m
        x_max = self.max_range_m
        y_max = min(x_max * (camera.width / 2) / camera.fx, x_max) + 0.5  # inf / huge -> x_max
        nx, ny = int(math.ceil(x_max / cell)), int(math.ceil(2 * y_max / cell))
        gi = np.floor(X / cell).astype(np.int32)
        gj = np.floor((Y + y_max) / cell).astype(np.int32)
        on_grid = (gi >= 0) & (gi < nx) & (gj >= 0) & (gj < ny)
        # walls and tall furniture: cells with points well above any head
        high = on_grid & (self.max_top_m + 0.1 < Z)
        tall = np.bincount(gi[high] * ny + gj[high], minlength=nx * ny).reshape(nx, ny) > 0
        inside = on_grid & (Z > 0.1) & (self.max_top_m + 0.1 >= Z)
        gi, gj, X, Y, Z, u, v = gi[inside], gj[inside], X[inside], Y[inside], Z[inside], u[inside], v[inside]
        zc = zv[inside]
        flat = gi * ny + gj
        band = (self.band_m[0] <= Z) & (self.band_m[1] >= Z)
        occupied = np.bincount(flat[band], minlength=nx * ny).reshape(nx, ny)
        occupied_free = ((occupied > 0) & ~tall).astype(np.uint8)
        # the stub widens the result to any numeric array; it is uint8 like its input (asarray does not copy)
        occ = np.asarray(cv2.morphologyEx(occupied_free, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)), np.uint8)
        occ &= ~self._grow_by_noise(tall.astype(np.uint8))
        n_labels, labels = cv2.connectedComponents(occ, connectivity=8)
        if n_labels <= 1:
            return []
        point_label = labels.reshape(-1)[flat]

        # per-blob statistics in one pass: sort the labelled points by blob
        order = np.argsort(point_label, kind="stable")
        sorted_labels = point_label[order]
        starts = np.searchsorted(sorted_labels, np.arange(n_labels + 1))
        parts: list[np.ndarray] = []
        for k in range(1, n_labels):
            idx = order[starts[k] : starts[k + 1]]
            if len(idx) == 0:
                continue
            parts.extend(self._split(idx, X, Y, Z))
        if self.merge_occluded:
            parts = self._merge_across_occluders(parts, X, Y, zc, u, v, depth_mm, camera)
        detections: list[Detection] = []
        depths: list[float] = []
        for members in parts:
            det = self._blob(members, X, Y, Z, u, v, band, camera)
            if det is not None:
                detections.append(det)
                depths.append(float(np.median(zc[members])))
        if self.widen_width_m > 0 and detections:
            detections = self._widen_behind_occluders(detections, depths, depth_mm, camera)
        return detections

    def _widen_behind_occluders(
        self, detections: list[Detection], depths: list[float], depth_mm: np.ndarray, camera: CameraModel
    ) -> list[Detection]:
        """Widen a box narrower than ``widen_width_m`` at its depth towards a side where the
        person disappears behind something nearer or into a hole in the depth image.

        The visible extent of a partly hidden person is unknown: small parts (a hand, a shoulder)
        often show beyond the occluder, or lie in a sensor dropout. ``widen_width_m`` lies between
        the width of a half-hidden body and a whole one, so the box overlaps either well.
        Zeros touching the top of the image or covering a large area are out of range (nothing
        there), not dropouts, and do not widen.
        """
        s = self.stride
        sub = depth_mm[s // 2 :: s, s // 2 :: s]
        hole: np.ndarray | None = None
        out = []
        for det, z_m in zip(detections, depths):
            x0, y0, x1, y1 = det.box
            target = camera.fx * self.widen_width_m / max(z_m, 0.3)
            room = target - (x1 - x0)
            r0, r1 = int((y0 + 0.15 * (y1 - y0)) // s), int((y0 + 0.7 * (y1 - y0)) // s)  # shoulders to hips
            if room <= s or r1 - r0 < 3:
                out.append(det)
                continue
            if hole is None:
                zero = (sub == 0).astype(np.uint8)
                _n, labels, stats, _ = cv2.connectedComponentsWithStats(zero, connectivity=4)
                dropout = (stats[:, cv2.CC_STAT_TOP] > 0) & (stats[:, cv2.CC_STAT_AREA] < 0.08 * zero.size)
                dropout[0] = False  # background label of the non-zero pixels
                hole = dropout[labels] & (zero > 0)
            near_mm = (z_m - self.merge_depth_m) * 1000.0
            sides = []
            for c0, c1 in ((int(x0 // s) - 4, int(x0 // s) - 1), (int(math.ceil(x1 / s)) + 1, int(math.ceil(x1 / s)) + 4)):
                c0, c1 = max(0, c0), min(sub.shape[1], c1)
                if c1 <= c0:
                    sides.append(False)
                    continue
                strip = sub[r0:r1, c0:c1]
                hidden = ((strip > 0) & (strip < near_mm)) | hole[r0:r1, c0:c1]
                sides.append(bool(hidden.mean() >= 0.5))
            if not any(sides):
                out.append(det)
                continue
            grow_left = room / 2 if all(sides) else (room if sides[0] else 0.0)
            box = clip_box((x0 - grow_left, y0, x1 + (room - grow_left if sides[1] else 0.0), y1), camera)
            out.append(Detection(box, det.score, det.position))
        return out

    def _merge_across_occluders(
        self,
        parts: list[np.ndarray],
        X: np.ndarray,
        Y: np.ndarray,
        zc: np.ndarray,
        u: np.ndarray,
        v: np.ndarray,
        depth_mm: np.ndarray,
        camera: CameraModel,
    ) -> list[np.ndarray]:
        """Join the pieces of one person that a nearer object (or a hole in the depth) cuts apart.

        A person standing behind a nearer one is often seen on both sides of it: two slivers at the
        same distance whose floor cells are separated by the hidden middle, so they form two blobs
        (or two blobs too small to keep). Two pieces are joined when they lie at about the same
        camera depth (``merge_depth_m``), together span no more than one person's width
        (``person_width_m``, from the metric depth and the focal length), and the image columns
        between them, over their common rows, show no background: every pixel there is nearer
        than the pieces (the occluder) or has no reading. Two people side by side fail the width
        test; a person beside a gap onto the wall behind fails the background test.
        """
        if len(parts) < 2:
            return parts
        s = self.stride
        stats = []
        for k, idx in enumerate(parts):
            if len(idx) < 3:
                continue
            stats.append(
                (
                    k,
                    float(np.median(zc[idx])),
                    float(np.median(X[idx])),
                    float(np.median(Y[idx])),
                    int(u[idx].min()),
                    int(u[idx].max()),
                    int(v[idx].min()),
                    int(v[idx].max()),
                )
            )
        parent = list(range(len(parts)))

        def root(a: int) -> int:
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        span = {k: (u0, u1) for k, _, _, _, u0, u1, _, _ in stats}
        for a in range(len(stats)):
            ka, za, xa, ya, ua0, ua1, va0, va1 = stats[a]
            for b in range(a + 1, len(stats)):
                kb, zb, xb, yb, ub0, ub1, vb0, vb1 = stats[b]
                if abs(za - zb) > self.merge_depth_m or math.hypot(xa - xb, ya - yb) > self.person_width_m:
                    continue
                left, right = (ua1, ub0) if ua1 < ub0 else (ub1, ua0)
                if right - left <= s:  # touching or overlapping columns: not an occluder's gap
                    continue
                ra, rb = root(ka), root(kb)
                if ra == rb:
                    continue
                u0 = min(span[ra][0], span[rb][0])
                u1 = max(span[ra][1], span[rb][1])
                z_far = max(za, zb)
                if (u1 - u0 + s) * z_far / camera.fx > self.person_width_m:
                    continue
                r0, r1 = max(va0, vb0), min(va1, vb1)
                if r1 - r0 < 4 * s:
                    continue
                gap = depth_mm[r0 : r1 + 1 : s, left + 1 : right : s]
                if gap.size == 0:
                    continue
                background = np.count_nonzero(gap > (z_far + self.merge_depth_m) * 1000.0)
                if background > self.max_gap_background * gap.size:
                    continue
                parent[rb] = ra
                span[ra] = (u0, u1)
        groups: dict[int, list[np.ndarray]] = {}
        for k, idx in enumerate(parts):
            groups.setdefault(root(k), []).append(idx)
        return [g[0] if len(g) == 1 else np.concatenate(g) for g in groups.values()]

    def _grow_by_noise(self, mask: np.ndarray) -> np.ndarray:
        """Dilate a floor mask (rows = distance) by about 2.5 sigma of the depth noise at each
        distance, so that a noisy wall's scattered points are all caught."""
        out = np.zeros_like(mask)
        rows = mask.shape[0]
        edges = [0.0, 3.0, 4.5, 6.0, 7.0, 100.0]
        for lo, hi in itertools.pairwise(edges):
            r0, r1 = int(lo / self.cell_m), min(rows, int(math.ceil(hi / self.cell_m)))
            if r0 >= rows:
                break
            sigma = float(kinect_sigma_m(np.float64(hi if hi < 50 else 8.0)))
            k = 1 + 2 * max(1, int(math.ceil(2.5 * sigma / self.cell_m)))
            grown = cv2.dilate(mask, np.ones((k, k), np.uint8))
            out[r0:r1] = grown[r0:r1]
        return out

    def _split(self, idx: np.ndarray, X: np.ndarray, Y: np.ndarray, Z: np.ndarray) -> list[np.ndarray]:
        """Split a blob too wide for one person at its head tops: local maxima of the per-cell
        top height, at least ``split_width_m / 2`` apart, each seeds one person; points go to
        the nearest seed on the floor."""
        px, py = X[idx], Y[idx]
        ext = math.hypot(float(np.percentile(px, 98) - np.percentile(px, 2)), float(np.percentile(py, 98) - np.percentile(py, 2)))
        if ext < self.split_width_m:
            return [idx]
        cell = self.cell_m * 2  # head-sized cells
        ci = np.floor(px / cell).astype(np.int64)
        cj = np.floor(py / cell).astype(np.int64)
        key = (ci - ci.min()) * (cj.max() - cj.min() + 1) + (cj - cj.min())
        uniq, inverse = np.unique(key, return_inverse=True)
        top = np.full(len(uniq), -np.inf)
        np.maximum.at(top, inverse, Z[idx])
        cx = np.zeros(len(uniq))
        cy = np.zeros(len(uniq))
        cnt = np.bincount(inverse, minlength=len(uniq)).astype(np.float64)
        cx = np.bincount(inverse, weights=px, minlength=len(uniq)) / cnt
        cy = np.bincount(inverse, weights=py, minlength=len(uniq)) / cnt
        radius = self.split_width_m / 2
        top_at = dict(zip(uniq.tolist(), top.tolist()))
        span_j = int(cj.max() - cj.min() + 1)
        i_min, j_min = int(ci.min()), int(cj.min())

        def dip_between(a: int, b: int) -> bool:
            # a second head, not a shoulder of the first: somewhere between the two tops the
            # height profile falls ``split_dip_m`` below the lower one (the gap between two heads)
            n = max(2, int(math.ceil(2 * math.hypot(cx[a] - cx[b], cy[a] - cy[b]) / cell)))
            floor_level = min(top[a], top[b]) - self.split_dip_m
            for t in np.linspace(0.0, 1.0, n + 1)[1:-1]:
                qi = int(math.floor((cx[a] + t * (cx[b] - cx[a])) / cell)) - i_min
                qj = int(math.floor((cy[a] + t * (cy[b] - cy[a])) / cell)) - j_min
                if top_at.get(qi * span_j + qj, -math.inf) <= floor_level:
                    return True
            return False

        seeds: list[int] = []
        for c in np.argsort(-top):
            if top[c] < self.min_top_m:
                break
            if all(
                (cx[c] - cx[s]) ** 2 + (cy[c] - cy[s]) ** 2 >= radius**2 and (self.split_dip_m <= 0 or dip_between(int(c), s))
                for s in seeds
            ):
                seeds.append(int(c))
        if len(seeds) < 2:
            return [idx]
        d2 = (px[:, None] - cx[seeds][None, :]) ** 2 + (py[:, None] - cy[seeds][None, :]) ** 2
        owner = np.argmin(d2, axis=1)
        return [idx[owner == k] for k in range(len(seeds)) if np.any(owner == k)]

    def _blob(self, idx, X, Y, Z, u, v, band, camera: CameraModel) -> Detection | None:
        in_band = idx[band[idx]]
        if len(in_band) == 0:
            return None
        xm, ym = float(np.median(X[in_band])), float(np.median(Y[in_band]))
        dist = math.hypot(xm, ym)
        # expected number of band points ~ 1/distance^2 (pixel area), relative to stride
        need = max(self.min_points_1m / max(dist, 0.5) ** 2, self.min_band_px) / (self.stride**2)
        if len(in_band) < need or len(idx) * self.stride**2 < self.min_visible_px:
            return None
        top = float(np.percentile(Z[idx], 98))
        if not (self.min_top_m <= top <= self.max_top_m):
            return None
        px, py = X[in_band], Y[in_band]
        ext = math.hypot(float(np.percentile(px, 98) - np.percentile(px, 2)), float(np.percentile(py, 98) - np.percentile(py, 2)))
        if ext > self.max_footprint_m:
            return None
        s = self.stride
        half = s / 2.0
        x0, x1 = float(u[idx].min()) - half + 0.5, float(u[idx].max()) + half + 0.5
        y0, y1 = float(v[idx].min()) - half + 0.5, float(v[idx].max()) + half + 0.5
        foot = camera.project(np.array([[xm, ym, 0.0]]))[0]
        if np.isfinite(foot[1]):
            y1 = max(y1, float(foot[1]))
        score = float(min(1.0, len(in_band) / (3 * need + 1e-9))) * float(min(1.0, top / 1.5))
        return Detection(clip_box((x0, y0, x1, y1), camera), score, (xm, ym))
