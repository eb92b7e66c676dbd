"""The live view's delay in a real browser: how long after a groups payload reaches Zenoh the page has
drawn it, on the demo at 10 fps (issue 16's target: a new frame within 200 ms of its groups payload).

The demo pipeline runs on the loopback (router, detector, orientation, grouper, demo camera at
``--rate`` fps for ``--frames`` frames), ``python -m services.grouper view`` as its own process, and
Debian's headless Chromium shows the page (``benchmarks/live_view_probe.py``). Per groups payload:
the page's draw time (``performance.timeOrigin + performance.now()`` in the animation frame that drew
it) minus the time the benchmark's own Zenoh subscriber received the same payload (``time.time_ns``,
the same machine clock). Both ways of carrying the camera image are measured, one after the other on
the same pipeline: ``inline`` (the JPEG in the event, base64) and ``url`` (the page fetches it).

    python -m benchmarks.bench_live_view [--frames 300] [--rate 10] [--save] [--screenshot PNG]

``--save`` writes ``benchmarks/results/live-view.json`` (the RESULTS.md section's document);
``live_view_data()`` measures, ``live_view_section(data)`` renders the section from that data only.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks.live_view_probe import probe
from benchmarks.results_common import machine

COMMAND = "python -m benchmarks.bench_live_view"
FRAMES = 300
RATE = 10.0
MODES = ("inline", "url")
TARGET_MS = 200.0


def live_view_data(frames: int = FRAMES, rate: float = RATE, screenshot: Path | None = None) -> dict[str, Any]:
    """Measure both image modes; the dict the section renders (figures in ms)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench-live-view-") as tmp:
        runs = probe(Path(tmp), frames=frames, rate=rate, image_modes=MODES, screenshot=screenshot)
    args = [] if (frames, rate) == (FRAMES, RATE) else ["--frames", str(frames), "--rate", f"{rate:g}"]
    return {
        "command": " ".join([COMMAND, *args]),
        "frames": frames,
        "rate_fps": rate,
        "target_ms": TARGET_MS,
        "browser": runs[0].browser if runs else "",
        "machine": machine(load_average_1min=round(os.getloadavg()[0], 2)),
        "seconds": round(time.perf_counter() - t0, 1),
        "modes": [run.summary() for run in runs],
        "page_errors": sorted({e for run in runs for e in run.page_errors}),
    }


def _ms(value: float | None) -> str:
    return "–" if value is None else f"{value:.1f}"


def live_view_section(data: dict[str, Any]) -> str:
    """The RESULTS.md section, rendered from ``live_view_data()``'s dict only."""
    lines = [
        "## Live view in the browser",
        "",
        f"`python -m services.grouper view` on the demo pipeline ({data['rate_fps']:g} fps, {data['frames']} frames per mode,",
        f"everything on the loopback of one machine), the page in headless {data['browser']} (playwright). Delay = the",
        "page's draw time of a groups payload (the animation frame that drew it) minus the time the benchmark's own",
        f"Zenoh subscriber received that payload, same clock; target ≤ {data['target_ms']:.0f} ms. `inline`: the camera",
        "JPEG travels in the event (base64, the default); `url`: the page fetches it from the server.",
        "",
        "| image | payloads | shown | median (ms) | p95 (ms) | max (ms) | within target | 'nothing arrives' after (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for m in data["modes"]:
        within = "–" if m["within_200ms"] is None else f"{100 * m['within_200ms']:.1f}%"
        stale = "–" if m["stale_after_s"] is None else f"{m['stale_after_s']:.2f}"
        lines.append(
            f"| {m['image_mode']} | {m['payloads_received']} | {100 * m['fraction_shown']:.1f}% | {_ms(m['median_ms'])} | "
            f"{_ms(m['p95_ms'])} | {_ms(m['max_ms'])} | {within} | {stale} |"
        )
    mach = data["machine"]
    lines += [
        "",
        "'Nothing arrives' after: seconds from the demo camera's exit to the page's message (which the page shows",
        f"`--stale-s` = 1.5 s after its last payload). Machine: {mach['cpus']} CPUs ({mach['processor']}),",
        f"Python {mach['python']}, 1-minute load {mach['load_average_1min']} at the end; {data['seconds']:.0f} s.",
        "",
        f"    {data['command']}",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_live_view", description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=FRAMES, help="demo frames per image mode (default %(default)s)")
    ap.add_argument("--rate", type=float, default=RATE, help="demo frames per second (default %(default)s)")
    ap.add_argument("--screenshot", type=Path, default=None, help="write a screenshot of the page (first mode) here")
    ap.add_argument("--save", action="store_true", help="write benchmarks/results/live-view.json")
    args = ap.parse_args(argv)
    data = live_view_data(args.frames, args.rate, args.screenshot)
    print(live_view_section(data))
    if data["page_errors"]:
        print(f"page errors: {data['page_errors']}", file=sys.stderr)
    if args.save:
        from benchmarks.make_results import write_document

        print(f"wrote {write_document('live-view', data, data['command'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
