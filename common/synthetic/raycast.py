"""Analytic ray casting of ellipsoids, boxes and planes on a separable pixel grid.

The grid is given by its pixel columns ``us`` (W,) and rows ``vs`` (H,) (ascending; any spacing),
so one routine renders full frames, reduced-resolution frames and detector-like crops resampled
to a fixed size. The camera-frame ray of pixel (u, v) is d = ((u-cx)/fx, (v-cy)/fy, 1); with that
scaling the ray parameter of a hit *is* its depth (camera z), as a Kinect reports it.

Per ellipsoid {p : |M (p - c)| <= 1} the hit solves A t^2 + 2 B t + C = 0 with A = d'Gd,
B = g.d, C = |Mc|^2 - 1 (G = M'M, g = -M'Mc): a few multiply-adds per pixel, evaluated only
inside the ellipsoid's projected bounding box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.camera import CameraModel

# the 8 corners of a unit cube around the origin, as multipliers of a solid's scaled axes
_CORNER_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)


@dataclass
class RayHits:
    """Nearest hit per pixel: depth (H, W) float32 (inf = nothing), primitive index (H, W) int32
    (-1 = nothing) and a shading term in [0, 1] (cosine between ray and surface normal)."""

    depth: np.ndarray
    primitive: np.ndarray
    shade: np.ndarray


class RayCaster:
    """Accumulates primitives in camera coordinates and z-buffers them on one pixel grid."""

    def __init__(self, camera: CameraModel, us: np.ndarray, vs: np.ndarray) -> None:
        self.camera = camera
        self.us = np.asarray(us, dtype=np.float64)
        self.vs = np.asarray(vs, dtype=np.float64)
        xn, yn = camera.pixel_rays(self.us, self.vs)
        self.xn = xn.astype(np.float32)
        self.yn = yn.astype(np.float32)[:, None]
        h, w = len(self.vs), len(self.us)
        self.hits = RayHits(np.full((h, w), np.inf, np.float32), np.full((h, w), -1, np.int32), np.zeros((h, w), np.float32))
        self._rot = camera.rotation  # camera -> robot
        self._next = 0

    def _claim(self, count: int) -> int:
        first = self._next
        self._next += count
        return first

    def _window(self, corners_robot: np.ndarray) -> list[tuple[int, int, int, int] | None]:
        """Pixel-index windows (i0, i1, j0, j1) covering each primitive's projected corners
        (k, 8, 3); None where off-screen or behind the camera."""
        k = corners_robot.shape[0]
        pc = self.camera.robot_to_camera(corners_robot.reshape(-1, 3)).reshape(k, 8, 3)
        z = pc[:, :, 2]
        out: list[tuple[int, int, int, int] | None] = []
        near = z.min(axis=1) > 0.05
        zc = np.maximum(z, 0.05)
        u = self.camera.fx * pc[:, :, 0] / zc + self.camera.cx
        v = self.camera.fy * pc[:, :, 1] / zc + self.camera.cy
        i0 = np.searchsorted(self.us, u.min(axis=1) - 0.5)
        i1 = np.searchsorted(self.us, u.max(axis=1) + 0.5, side="right")
        j0 = np.searchsorted(self.vs, v.min(axis=1) - 0.5)
        j1 = np.searchsorted(self.vs, v.max(axis=1) + 0.5, side="right")
        for n in range(k):
            if near[n] and i1[n] > i0[n] and j1[n] > j0[n]:
                out.append((int(i0[n]), int(i1[n]), int(j0[n]), int(j1[n])))
            else:
                out.append(None)
        return out

    def _in_camera(self, centres: np.ndarray, axes: np.ndarray, extents: np.ndarray) -> tuple[list, np.ndarray, np.ndarray]:
        """What both solids need first: the pixel window of each one's bounding box (from its 8
        corners ``centre +- axes * extents``), its centre in camera coordinates (k, 3) and its axes
        rotated into the camera frame, ``R^T @ axes`` (k, 3, 3)."""
        corners = centres[:, None, :] + np.einsum("kij,mj->kmi", axes * extents[:, None, :], _CORNER_SIGNS)
        c_cam = self.camera.robot_to_camera(centres)
        axes_cam = np.einsum("ji,kjl->kil", self._rot, axes)
        return self._window(corners), c_cam, axes_cam

    def add_ellipsoids(self, centres: np.ndarray, axes: np.ndarray, radii: np.ndarray) -> int:
        """Ellipsoids in robot coordinates (centres (k,3), axes (k,3,3) columns, radii (k,3));
        returns the index of the first one (they get consecutive indices)."""
        k = len(centres)
        first = self._claim(k)
        if k == 0:
            return first
        windows, c_cam, axes_cam = self._in_camera(centres, axes, radii)
        m = np.transpose(axes_cam, (0, 2, 1)) / radii[:, :, None]  # rows = axes / radius
        o = -np.einsum("kij,kj->ki", m, c_cam)
        g_mat = np.einsum("kji,kjl->kil", m, m)
        g_vec = np.einsum("kji,kj->ki", m, o)
        c_term = np.einsum("ki,ki->k", o, o) - 1.0
        hits = self.hits
        for n, win in enumerate(windows):
            if win is None or c_term[n] <= 0:  # off-screen, or the camera is inside it
                continue
            i0, i1, j0, j1 = win
            xs = self.xn[i0:i1]
            ys = self.yn[j0:j1]
            G = g_mat[n]
            gv = g_vec[n]
            a = (G[0, 0] * xs + 2 * G[0, 2]) * xs + G[2, 2] + ((G[1, 1] * ys + 2 * G[1, 2]) * ys) + (2 * G[0, 1]) * ys * xs
            b = gv[0] * xs + gv[1] * ys + gv[2]
            disc = b * b - a * c_term[n]
            hit = disc > 0
            if not hit.any():
                continue
            root = np.sqrt(np.maximum(disc, 0))
            t = (-b - root) / a
            zs = hits.depth[j0:j1, i0:i1]
            closer = hit & (t < zs) & (t > 0)
            zs[closer] = t[closer]
            hits.primitive[j0:j1, i0:i1][closer] = first + n
            hits.shade[j0:j1, i0:i1][closer] = (root / np.sqrt(a))[closer]
        return first

    def add_boxes(self, centres: np.ndarray, axes: np.ndarray, half_sizes: np.ndarray) -> int:
        """Oriented boxes in robot coordinates (centres (k,3), axes (k,3,3), half sizes (k,3))."""
        k = len(centres)
        first = self._claim(k)
        if k == 0:
            return first
        windows, c_cam, axes_cam = self._in_camera(centres, axes, half_sizes)
        hits = self.hits
        for n, win in enumerate(windows):
            if win is None:
                continue
            i0, i1, j0, j1 = win
            xs = self.xn[i0:i1]
            ys = self.yn[j0:j1]
            norm = np.sqrt(xs * xs + ys * ys + 1.0)
            t_near = np.full((j1 - j0, i1 - i0), -np.inf, np.float32)
            t_far = np.full((j1 - j0, i1 - i0), np.inf, np.float32)
            shade = np.zeros((j1 - j0, i1 - i0), np.float32)
            for ax in range(3):
                e = axes_cam[n, :, ax]
                o = -float(e @ c_cam[n])
                dd = e[0] * xs + e[1] * ys + e[2]
                dd = np.where(np.abs(dd) < 1e-9, 1e-9, dd)
                t1 = (-half_sizes[n, ax] - o) / dd
                t2 = (half_sizes[n, ax] - o) / dd
                lo = np.minimum(t1, t2)
                hi = np.maximum(t1, t2)
                better = lo > t_near
                t_near = np.where(better, lo, t_near)
                shade = np.where(better, np.abs(dd) / norm, shade)
                t_far = np.minimum(t_far, hi)
            zs = hits.depth[j0:j1, i0:i1]
            closer = (t_near < t_far) & (t_near > 0) & (t_near < zs)
            zs[closer] = t_near[closer]
            hits.primitive[j0:j1, i0:i1][closer] = first + n
            hits.shade[j0:j1, i0:i1][closer] = shade[closer]
        return first

    def add_plane(self, point_robot: np.ndarray, normal_robot: np.ndarray, max_height: float | None = None) -> int:
        """An infinite plane (optionally only below ``max_height`` metres); returns its index."""
        first = self._claim(1)
        n = self._rot.T @ np.asarray(normal_robot, dtype=np.float64)
        p = self.camera.robot_to_camera(np.asarray(point_robot, dtype=np.float64))[0]
        c = float(n @ p)
        nd = (n[0] * self.xn + n[1] * self.yn + n[2]).astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = c / nd
        hits = self.hits
        closer = (t > 0) & (t < hits.depth)
        if max_height is not None:
            # height of the hit = camera height + t * (robot z of the ray)
            rz = self._rot[2, 0] * self.xn + self._rot[2, 1] * self.yn + self._rot[2, 2]
            closer &= self.camera.height_m + t * rz < max_height
        hits.depth[closer] = t[closer]
        hits.primitive[closer] = first
        norm = np.sqrt(self.xn * self.xn + self.yn * self.yn + 1.0)
        hits.shade[closer] = (np.abs(nd) / norm)[closer]
        return first
