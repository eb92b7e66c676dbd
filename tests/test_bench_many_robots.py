"""The many-robots benchmark's figures from recorded samples (no processes): latency per robot, lost
frames, backlog growth, the target verdict and the rendered section."""

from __future__ import annotations

import msgpack

from benchmarks.bench_many_robots import MAX_GROWTH_MS, many_robots_section, target_verdict
from benchmarks.bench_many_robots import _summarise as summarise

MS = 1_000_000


def _sample(key: str, stamp_ns: int, arrival_ns: int) -> tuple[str, int, bytes]:
    return key, arrival_ns, msgpack.packb({"stamp_ns": stamp_ns})


def test_latency_lost_frames_and_growth_per_robot():
    t0 = 1_000 * MS
    samples = []
    for i in range(30):  # robot a: 10 ms each; robot b: latency growing 2 ms a frame, every 10th frame lost
        stamp = t0 + i * 100 * MS
        samples.append(_sample("ns/a/people", stamp, stamp))
        samples.append(_sample("groups/a", stamp, stamp + 10 * MS))
        samples.append(_sample("ns/b/people", stamp + MS, stamp + MS))
        if i % 10:
            samples.append(_sample("groups/b", stamp + MS, stamp + MS + (5 + 2 * i) * MS))
    samples.append(_sample("groups/a", t0 - 50 * MS, t0))  # captured before the window: ignored
    out = summarise(samples, ("a", "b"), t0, t0 + 3_000 * MS)
    a, b = out["per_robot"]["a"], out["per_robot"]["b"]
    assert (a["sent"], a["received"], a["p50_ms"], a["p95_ms"], a["growth_ms"]) == (30, 30, 10.0, 10.0, 0.0)
    assert (b["sent"], b["received"]) == (30, 27) and out["lost"] == 3 and out["sent"] == 60
    assert out["worst_robot"] == "b" and out["p95_ms_worst_robot"] == b["p95_ms"] > 55
    assert out["growth_ms_worst_robot"] == b["growth_ms"] > MAX_GROWTH_MS
    assert out["groups_per_s"] == 19.0 and out["mean_bytes"]["people"] == len(msgpack.packb({"stamp_ns": t0}))


def _run(mode: str, robots: int, p95: float, growth: float) -> dict:
    per = {"p50_ms": 5.0, "p95_ms": p95}
    return {
        "mode": mode,
        "robots": robots,
        "groupers": 1 if mode == "shared" else robots,
        "groups_per_s": 10.0 * robots,
        "sent_per_s": 10.0 * robots,
        "p50_ms_median_robot": 5.0,
        "p95_ms_worst_robot": p95,
        "worst_robot": "robot3",
        "max_ms": p95 + 1,
        "growth_ms_worst_robot": growth,
        "lost": 0,
        "sent": 200 * robots,
        "dropped": 0,
        "grouper_cpu_cores": 0.5,
        "grouper_rss_mb": 380.0,
        "grouper_peak_rss_mb": 390.0,
        "router_cpu_cores": 0.1,
        "replay_cpu_cores": 0.1,
        "machine_busy_cores": 1.5,
        "per_robot": {"robot3": per},
        "mean_bytes": {"people": 1500, "groups": 3000},
    }


def test_the_target_needs_twenty_robots_on_one_grouper_within_both_limits():
    assert target_verdict([_run("shared", 20, 120.0, 2.0), _run("per-robot", 20, 500.0, 90.0)])["met"]
    assert not target_verdict([_run("shared", 20, 151.0, 2.0)])["met"]
    assert not target_verdict([_run("shared", 20, 100.0, MAX_GROWTH_MS + 1)])["met"]
    assert not target_verdict([_run("shared", 5, 10.0, 0.0)])["met"]


def test_section_names_the_verdict_and_the_command():
    runs = [_run("shared", 20, 120.0, 2.0), _run("per-robot", 20, 300.0, 1.0)]
    data = {
        "runs": runs,
        "verdict": target_verdict(runs),
        "rate_hz": 10.0,
        "dataset": "salsa_ps",
        "duration_s": 20.0,
        "warmup_s": 5.0,
        "machine": "2 CPUs",
        "load_average_at_start": 1.0,
        "seconds": 100,
    }
    text = many_robots_section(data)
    assert "**met**" in text and "worst robot's p95 120.0 ms (robot3)" in text
    assert "| 20 | 1 for all |" in text and "| 20 | 20 (one each) |" in text
    assert "python -m benchmarks.bench_many_robots" in text
