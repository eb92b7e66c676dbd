"""The live view in a real browser: the demo pipeline on the loopback, ``python -m services.grouper view``
as its own process, and Debian's headless Chromium (driven by playwright) showing the page.

``probe`` starts the router and the three services once, then for each image mode starts a view
server, opens the page, runs the demo camera for ``frames`` frames at ``rate`` fps and, while the page
draws, keeps the probe's own Zenoh receipt time of every groups payload (``time.time_ns``, the
same machine clock as the page's ``performance.timeOrigin + performance.now()``). When the camera has
stopped it waits for the page's "nothing arrives" message. What it returns is measured, nothing
judged: ``tests/test_live_view_browser.py`` asserts on it, ``benchmarks/bench_live_view.py`` reports it.

Chromium is ``/usr/bin/chromium`` (Debian's package; ``.ci/run`` installs it): playwright drives it
through ``executable_path`` and never downloads a browser. It runs headless with ``--no-sandbox``
(CI runs as root, where Chromium's sandbox refuses to start).
"""

from __future__ import annotations

import contextlib
import shutil
import statistics
import threading
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from common.messages import MessageError, groups
from common.runtime.local_pipeline import LocalPipeline, free_port

CHROMIUM = "/usr/bin/chromium"
SERVICES = ("detector", "orientation", "grouper")


class ProbeError(RuntimeError):
    """The probe could not run (no browser, a process that did not come up); the message says which."""


def chromium_path() -> str:
    """The browser to drive, or ``ProbeError`` saying how to install it (a missing browser is a failure)."""
    path = CHROMIUM if Path(CHROMIUM).is_file() else shutil.which("chromium")
    if not path:
        raise ProbeError(
            f"Debian's chromium is not installed ({CHROMIUM} missing): the live view's browser test needs it; "
            "install it with `apt-get install -y --no-install-recommends chromium` (.ci/run does so on CI)"
        )
    return path


@dataclass
class ModeRun:
    """One image mode's run: what the probe received and what the page drew, by seq."""

    image_mode: str
    frames: int
    rate: float
    robot: str
    received_ms: dict[int, float] = field(default_factory=dict)  # seq -> probe's receipt, ms since the epoch
    payload_groups: dict[int, list[str]] = field(default_factory=dict)  # seq -> confirmed group ids
    payload_tentative: dict[int, list[str]] = field(default_factory=dict)
    drawn_ms: dict[int, float] = field(default_factory=dict)  # seq -> page's draw time, ms since the epoch
    shown: dict[int, dict[str, list[str]]] = field(default_factory=dict)  # seq -> {"groups", "tentative"} drawn
    dom_snapshots: list[dict[str, Any]] = field(default_factory=list)  # {"seq", "ids"} read from the page's list
    seq_samples: list[int] = field(default_factory=list)  # the page's lastSeq, sampled while the demo ran
    stale_message: str | None = None  # the page's banner once the demo stopped
    stale_after_s: float | None = None  # seconds from the camera's end to that banner
    lost_message: str | None = None  # the banner once the view server was stopped
    page_errors: list[str] = field(default_factory=list)
    status: dict[str, Any] = field(default_factory=dict)  # the server's last status map, as the page got it
    screenshot: str | None = None
    browser: str = ""  # the browser's name and version

    def latencies_ms(self) -> list[float]:
        """Page draw time minus the probe's receipt of the same groups payload, per seq drawn."""
        return [self.drawn_ms[s] - self.received_ms[s] for s in sorted(self.drawn_ms) if s in self.received_ms]

    def summary(self) -> dict[str, Any]:
        lat = sorted(self.latencies_ms())
        received = len(self.received_ms)
        shown = sum(1 for s in self.drawn_ms if s in self.received_ms)
        return {
            "image_mode": self.image_mode,
            "frames": self.frames,
            "rate_fps": self.rate,
            "payloads_received": received,
            "payloads_shown": shown,
            "fraction_shown": round(shown / received, 4) if received else 0.0,
            "median_ms": round(statistics.median(lat), 1) if lat else None,
            "p95_ms": round(lat[min(len(lat) - 1, int(0.95 * len(lat)))], 1) if lat else None,
            "max_ms": round(lat[-1], 1) if lat else None,
            "within_200ms": round(sum(v <= 200 for v in lat) / len(lat), 4) if lat else None,
            "stale_after_s": None if self.stale_after_s is None else round(self.stale_after_s, 2),
        }


class _Receipts:
    """The probe's own subscriber to the groups key: receipt time and group ids per seq."""

    def __init__(self, session: Any, key: str) -> None:
        self.lock = threading.Lock()
        self.run: ModeRun | None = None

        def on_sample(sample: Any) -> None:
            t_ms = time.time_ns() / 1e6
            try:
                msg = groups.decode(sample.payload.to_bytes())
            except MessageError:
                return
            with self.lock:
                if self.run is not None:
                    self.run.received_ms[msg.seq] = t_ms
                    self.run.payload_groups[msg.seq] = [g.id for g in msg.groups]
                    self.run.payload_tentative[msg.seq] = [g.id for g in msg.tentative]

        self.sub = session.declare_subscriber(key, on_sample)


def http_ok(url: str, timeout_s: float) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as resp:
            return resp.status == 200
    except OSError:
        return False


def wait_until(predicate: Any, timeout_s: float, step_s: float = 0.1) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step_s)
    return None


PAGE_STATE = """() => {
  const v = window.growlView;
  const list = document.getElementById('groups-list');
  return {lastSeq: v.lastSeq, framesShown: v.framesShown, message: v.message, connected: v.connected,
          listSeq: list.dataset.seq, listIds: [...list.querySelectorAll('li[data-group-id]')].map(li => li.dataset.groupId)};
}"""


def probe(
    log_dir: Path,
    frames: int = 120,
    rate: float = 10.0,
    image_modes: tuple[str, ...] = ("inline",),
    stale_s: float = 1.5,
    screenshot: Path | None = None,
    seed: int = 0,
) -> list[ModeRun]:
    """Run the pipeline once and the page once per image mode; ``ProbeError`` if something did not come up."""
    from playwright.sync_api import sync_playwright

    browser_path = chromium_path()
    pipeline = LocalPipeline(log_dir, prefix="lv")
    runs: list[ModeRun] = []
    try:
        pipeline.start_router()
        pipeline.start("detector", "-m", "services.detector", "--backend", "depth")
        pipeline.start("orientation", "-m", "services.orientation")
        pipeline.start("grouper", "-m", "services.grouper", "--method", "growl")
        try:
            pipeline.wait_services(set(SERVICES), 90)
        except Exception as exc:
            raise ProbeError(str(exc)) from None
        assert pipeline.session is not None
        receipts = _Receipts(pipeline.session, pipeline.keys.groups)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=browser_path, headless=True, args=["--no-sandbox"])
            try:
                for i, mode in enumerate(image_modes):
                    run = ModeRun(mode, frames, rate, pipeline.keys.robot, browser=f"chromium {browser.version}")
                    with receipts.lock:
                        receipts.run = run
                    shot = screenshot if (screenshot is not None and i == 0) else None
                    _one_mode(pipeline, browser, run, stale_s, shot, seed)
                    with receipts.lock:
                        receipts.run = None
                    runs.append(run)
            finally:
                browser.close()
        receipts.sub.undeclare()
    finally:
        pipeline.stop_all()
    return runs


def _one_mode(pipeline: LocalPipeline, browser: Any, run: ModeRun, stale_s: float, screenshot: Path | None, seed: int) -> None:
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    port = free_port()
    name = f"view-{run.image_mode}"
    view = pipeline.start(
        name, "-m", "services.grouper", "view", "--port", str(port), "--image", run.image_mode,
        "--stale-s", str(stale_s), "--duration", "300",
    )  # fmt: skip
    url = f"http://127.0.0.1:{port}/"
    try:
        if not wait_until(lambda: view.poll() is not None or http_ok(url + "status.json", 1.0), 30):
            raise ProbeError(f"the view server did not answer on {url} within 30 s:\n{pipeline.log_text(name)}")
        if view.poll() is not None:
            raise ProbeError(f"the view server exited with status {view.returncode}:\n{pipeline.log_text(name)}")
        page = browser.new_page(viewport={"width": 1440, "height": 600})
        page.on("pageerror", lambda exc: run.page_errors.append(str(exc)))
        page.on("console", lambda msg: run.page_errors.append(msg.text) if msg.type == "error" else None)
        page.goto(url)
        page.wait_for_function("() => window.growlView && window.growlView.connected", timeout=10_000)
        demo = pipeline.start(
            "demo", "-m", "services.sources", "demo", "--rate", str(run.rate), "--frames", str(run.frames),
            "--seed", str(seed), "--wait-subscriber", "20",
        )  # fmt: skip
        shot_at = None
        while demo.poll() is None:
            state = page.evaluate(PAGE_STATE)
            if state["lastSeq"] is not None:
                run.seq_samples.append(int(state["lastSeq"]))
                run.dom_snapshots.append({"seq": int(state["listSeq"]), "ids": state["listIds"]})
            if screenshot is not None and shot_at is None and state["listIds"] and len(run.seq_samples) > 20:
                page.screenshot(path=str(screenshot))
                run.screenshot = str(screenshot)
                shot_at = state["lastSeq"]
            time.sleep(0.25)
        pipeline.procs.pop("demo", None)
        ended = time.monotonic()
        if demo.returncode != 0:
            raise ProbeError(f"the demo camera exited with status {demo.returncode}:\n{pipeline.log_text('demo')}")
        with contextlib.suppress(PlaywrightTimeout):  # the message never came: the caller judges that
            page.wait_for_function("() => window.growlView.message.startsWith('no groups')", timeout=(stale_s + 8) * 1000)
            run.stale_after_s = time.monotonic() - ended
        final = page.evaluate("() => ({drawTimes: window.growlView.drawTimes, shown: window.growlView.shown,"
                              " message: window.growlView.message, status: window.growlView.status})")  # fmt: skip
        run.stale_message = final["message"] or None
        run.drawn_ms = {int(k): float(v) for k, v in final["drawTimes"].items()}
        run.shown = {int(k): v for k, v in final["shown"].items()}
        run.status = final["status"] or {}
        if screenshot is not None and run.screenshot is None:
            page.screenshot(path=str(screenshot))
            run.screenshot = str(screenshot)
        pipeline.stop(name)  # the stream drops: the page must say so (and keep trying to reconnect)
        with contextlib.suppress(PlaywrightTimeout):
            page.wait_for_function("() => window.growlView.message.startsWith('connection')", timeout=5_000)
        run.lost_message = page.evaluate("() => window.growlView.message") or None
        page.close()
    finally:
        if name in pipeline.procs:
            pipeline.stop(name)
