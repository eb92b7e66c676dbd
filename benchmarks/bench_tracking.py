"""Cost per frame of person tracking and group tracking versus crowd size, on one CPU core.

    python -m benchmarks.bench_tracking [--sizes 6 18 50 200] [--frames 300] [--warmup 20] [--seed 0] [--profile N]

Random walkers in a square room whose side grows with the crowd (one person per 4 m^2 on average):
each keeps a velocity that wanders (0.3 m/s^2 random acceleration, speeds capped at 1.5 m/s) and
bounces off the walls; each frame (10 fps) measures everyone with 5 cm position noise, 10 deg
facing noise and a colour signature (``common.colour_signature``, fixed per walker, 0.01 noise per
entry), and misses each person with probability 0.05 (so tracks coast). ``PersonTracker.update``
runs on the measurements with a camera view as the orientation service gives it (``TrackView`` of
the default camera at the origin, looking along +x: each missed track is tested for being in view
and behind a nearer person); the confirmed tracks are grouped by a proximity rule (connected
components of people within 1.2 m, not timed: that is the grouping method's cost) and
``GroupTracker.update`` runs on those groups, with the confirmed ids as the frame's people (for
its holds). Medians of ``time.perf_counter`` over the timed
frames, after the warm-up frames, with numpy's BLAS limited to one thread ("both": the median of
the per-frame sums); beside it the thread's CPU time for the same two calls (``time.thread_time``,
which leaves out time spent waiting for a core on a shared machine; its resolution is coarse on
some systems, so read it as a median only). ``--profile N`` prints
the top N functions of a cProfile run of the largest size.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: must be set before numpy is imported

import argparse
import cProfile
import io
import math
import pstats
import statistics
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from common.camera import DEFAULT_CAMERA
from services.grouper.group_tracking import GroupTracker
from services.orientation.tracking import MeasuredPerson, PersonTracker
from services.orientation.tracking.visibility import TrackView

SIZES = (6, 18, 50, 200)
FPS = 10
GROUP_DISTANCE_M = 1.2
MISS_PROBABILITY = 0.05


@dataclass
class Walkers:
    """People wandering in a square room of side ``side`` m."""

    xy: np.ndarray
    v: np.ndarray
    side: float
    colours: np.ndarray  # (n, 6) each walker's colour signature

    @classmethod
    def random(cls, rng: np.random.Generator, n: int) -> Walkers:
        side = math.sqrt(4.0 * n)
        return cls(rng.uniform(0, side, (n, 2)), rng.normal(0, 0.5, (n, 2)), side, rng.uniform(0.05, 0.95, (n, 6)))

    def step(self, rng: np.random.Generator, dt: float) -> None:
        self.v += rng.normal(0, 0.3 * math.sqrt(dt), self.v.shape)
        speed = np.linalg.norm(self.v, axis=1, keepdims=True)
        self.v *= np.minimum(1.0, 1.5 / np.maximum(speed, 1e-9))
        self.xy += self.v * dt
        for axis in (0, 1):
            low, high = self.xy[:, axis] < 0, self.xy[:, axis] > self.side
            self.v[low | high, axis] *= -1
            self.xy[:, axis] = np.clip(self.xy[:, axis], 0, self.side)

    def measure(self, rng: np.random.Generator) -> list[MeasuredPerson]:
        seen = rng.random(len(self.xy)) >= MISS_PROBABILITY
        noisy = self.xy + rng.normal(0, 0.05, self.xy.shape)
        theta = np.arctan2(self.v[:, 1], self.v[:, 0]) + rng.normal(0, math.radians(10), len(self.xy))
        order = rng.permutation(np.flatnonzero(seen))
        colours = np.clip(self.colours + rng.normal(0, 0.01, self.colours.shape), 0, 1).tolist()
        return [MeasuredPerson(float(noisy[i, 0]), float(noisy[i, 1]), float(theta[i]), colours=tuple(colours[i])) for i in order]


def proximity_groups(ids: list[str], xy: np.ndarray) -> list[tuple[str, ...]]:
    """Connected components (two people or more) of the graph 'within GROUP_DISTANCE_M'."""
    if len(ids) < 2:
        return []
    d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2)
    i, j = np.nonzero(np.triu(d < GROUP_DISTANCE_M, 1))
    _, labels = connected_components(coo_matrix((np.ones(len(i)), (i, j)), shape=(len(ids), len(ids))), directed=False)
    members: dict[int, list[str]] = {}
    for k, label in enumerate(labels.tolist()):
        members.setdefault(label, []).append(ids[k])
    return [tuple(m) for m in members.values() if len(m) >= 2]


@dataclass
class Timings:
    """Per-frame wall and CPU times (s) of both trackers, and the mean numbers of tracks and group tracks."""

    people_wall: list[float]
    groups_wall: list[float]
    both_cpu: list[float]
    tracks: float
    groups: float


def run(n: int, frames: int, warmup: int, seed: int) -> Timings:
    """Run one crowd of ``n`` walkers; time each frame's two tracker updates."""
    rng = np.random.default_rng(seed)
    world = Walkers.random(rng, n)
    people_tracker, group_tracker = PersonTracker(), GroupTracker()
    view = TrackView.from_camera(DEFAULT_CAMERA)  # at the origin, looking along +x: some missed tracks out of view
    t_people: list[float] = []
    t_groups: list[float] = []
    cpu: list[float] = []
    n_tracks, n_groups = [], []
    for k in range(warmup + frames):
        world.step(rng, 1.0 / FPS)
        measured = world.measure(rng)
        stamp_ns = k * (1_000_000_000 // FPS)
        c0, t0 = time.thread_time(), time.perf_counter()
        result = people_tracker.update(stamp_ns, measured, view)  # as the service: judged against the camera's view
        t1, c1 = time.perf_counter(), time.thread_time()
        confirmed = result.confirmed()
        groups = proximity_groups([t.track_id for t in confirmed], np.array([[t.x, t.y] for t in confirmed]).reshape(-1, 2))
        c2, t2 = time.thread_time(), time.perf_counter()
        group_result = group_tracker.update(stamp_ns, groups, [t.track_id for t in confirmed])
        t3, c3 = time.perf_counter(), time.thread_time()
        if k >= warmup:
            t_people.append(t1 - t0)
            t_groups.append(t3 - t2)
            cpu.append((c1 - c0) + (c3 - c2))
            n_tracks.append(len(confirmed))
            n_groups.append(len(group_result.groups))
    return Timings(t_people, t_groups, cpu, statistics.mean(n_tracks), statistics.mean(n_groups))


def table(sizes, frames: int, warmup: int, seed: int) -> list[str]:
    lines = [
        "| people | confirmed tracks (mean) | group tracks (mean) | PersonTracker.update (ms) | GroupTracker.update (ms) "
        "| both (ms) | both, CPU time of the thread (ms) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n in sizes:
        t = run(n, frames, warmup, seed)
        both = statistics.median(a + b for a, b in zip(t.people_wall, t.groups_wall))
        lines.append(
            f"| {n} | {t.tracks:.1f} | {t.groups:.1f} | {1e3 * statistics.median(t.people_wall):.3f} "
            f"| {1e3 * statistics.median(t.groups_wall):.3f} | {1e3 * both:.3f} "
            f"| {1e3 * statistics.median(t.both_cpu):.3f} |"
        )
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--frames", type=int, default=300, help="timed frames per size")
    ap.add_argument("--warmup", type=int, default=20, help="untimed frames first (tracks get confirmed)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--profile", type=int, default=0, metavar="N", help="also print the top N functions (cumulative) of the largest size"
    )
    args = ap.parse_args(argv)
    print(f"{args.frames} timed frames after {args.warmup} warm-up frames per size, seed {args.seed}, one BLAS thread")
    print("\n".join(table(args.sizes, args.frames, args.warmup, args.seed)))
    if args.profile:
        profiler = cProfile.Profile()
        profiler.enable()
        run(max(args.sizes), args.frames, args.warmup, args.seed)
        profiler.disable()
        out = io.StringIO()
        pstats.Stats(profiler, stream=out).sort_stats("cumulative").print_stats(args.profile)
        print(out.getvalue())


if __name__ == "__main__":
    main()
