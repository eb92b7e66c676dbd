"""The live view in a real browser: the demo pipeline on the loopback (router, detector, orientation,
grouper and the demo camera at 10 fps), ``python -m services.grouper view`` as its own process, and
Debian's headless Chromium showing the page (``benchmarks/live_view_probe.py`` runs all of it).

The test's own Zenoh subscriber receives every groups payload; the page must draw exactly the group
ids of the payload of the same seq, keep drawing new seqs, and say so when the camera stops and when
the view server goes away. Chromium missing is a failure, not a skip (CI installs it, .ci/run). The
draw-minus-receipt times are recorded (``record_property`` and printed), never asserted here: the
benchmark (``python -m benchmarks.bench_live_view``) reports them against the 200 ms target.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from benchmarks.live_view_probe import ModeRun, ProbeError, chromium_path, http_ok, probe, wait_until
from common.messages import groups
from common.runtime.local_pipeline import LocalPipeline, free_port
from tests.test_live_view import make_groups

pytestmark = pytest.mark.slow
FRAMES = 100  # 10 s of the demo at 10 fps


def _need_browser() -> str:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        pytest.fail("playwright is not installed: the live view's browser test needs the test extra (pip install '.[test]')")
    try:
        return chromium_path()
    except ProbeError as exc:
        pytest.fail(str(exc))


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> ModeRun:
    _need_browser()
    try:
        runs = probe(tmp_path_factory.mktemp("live-view"), frames=FRAMES, image_modes=("inline",))
    except ProbeError as exc:
        pytest.fail(str(exc))
    return runs[0]


def test_page_draws_the_groups_of_each_payload(run: ModeRun) -> None:
    assert not run.page_errors, f"the page logged errors: {run.page_errors}"
    drawn = sorted(s for s in run.shown if s in run.payload_groups)
    assert len(drawn) >= len(run.payload_groups) // 2, (
        f"the page drew {len(drawn)} of the {len(run.payload_groups)} groups payloads the test received"
    )
    for seq in drawn:
        assert run.shown[seq]["groups"] == run.payload_groups[seq], (
            f"seq {seq}: the page drew {run.shown[seq]['groups']}, the payload has {run.payload_groups[seq]}"
        )
        assert run.shown[seq]["tentative"] == run.payload_tentative[seq], f"seq {seq}: tentative groups differ"
    assert any(run.payload_groups[s] for s in drawn), "the demo formed no confirmed group while the page was open"


def test_page_list_shows_the_payload_group_ids(run: ModeRun) -> None:
    """The page's own group list (DOM), read while the demo ran, names the groups of its seq's payload."""
    checked = [snap for snap in run.dom_snapshots if snap["seq"] in run.payload_groups]
    assert len(checked) >= 10, f"only {len(checked)} snapshots of the page's list matched a received payload"
    for snap in checked:
        want = run.payload_groups[snap["seq"]] + run.payload_tentative[snap["seq"]]
        assert snap["ids"] == want, f"seq {snap['seq']}: the page lists {snap['ids']}, the payload has {want}"
    assert any(snap["ids"] for snap in checked), "the page never listed a group"


def test_page_updates_at_the_frame_rate(run: ModeRun) -> None:
    seqs = run.seq_samples
    assert seqs == sorted(seqs), "the page's seq went backwards"
    assert len(set(seqs)) >= 10, f"the page showed only {len(set(seqs))} different seqs while sampled: {seqs}"
    assert len(run.drawn_ms) >= FRAMES // 2, f"{len(run.drawn_ms)} frames drawn of {FRAMES} published"
    assert run.status.get("bad_payloads") == {"groups": 0, "camera": 0}
    assert run.status.get("images_received", 0) >= FRAMES // 2


def test_page_says_when_nothing_arrives(run: ModeRun) -> None:
    assert run.stale_message is not None, "no message on the page after the camera stopped"
    assert run.stale_message.startswith(f"no groups from robot {run.robot} for "), run.stale_message
    assert run.stale_message.endswith("is the pipeline running?"), run.stale_message


def test_page_says_when_the_stream_drops(run: ModeRun) -> None:
    assert run.lost_message is not None and run.lost_message.startswith("connection to the view server lost"), run.lost_message


def test_draw_time_after_receipt_is_recorded(run: ModeRun, record_property: pytest.RecordProperty) -> None:
    """Page draw time minus the test's receipt of the same payload (same clock): recorded, not judged."""
    latencies = run.latencies_ms()
    assert len(latencies) == len([s for s in run.drawn_ms if s in run.received_ms])
    summary = run.summary()
    record_property("live_view_draw_minus_receipt", json.dumps(summary))
    print(f"live view, draw minus receipt: {json.dumps(summary)}")


def test_page_without_camera_frames_says_the_image_is_not_available(tmp_path: Path) -> None:
    """Groups only, as a viewer role of the secure split gets them (it may not read the camera keys), and
    a malformed payload on each key: the page draws the groups, says the camera image is not available
    and counts the bad payloads in its status, and the server carries on."""
    from playwright.sync_api import sync_playwright

    browser_path = _need_browser()
    p = LocalPipeline(tmp_path, prefix="lvc")
    try:
        p.start_router()
        assert p.session is not None
        port = free_port()
        view = p.start("view", "-m", "services.grouper", "view", "--port", str(port), "--duration", "60")
        url = f"http://127.0.0.1:{port}/"
        assert wait_until(lambda: view.poll() is not None or http_ok(url + "status.json", 1.0), 30), p.log_text("view")
        assert view.poll() is None, p.log_text("view")
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=browser_path, headless=True, args=["--no-sandbox"])
            page = browser.new_page()
            page.goto(url)
            page.wait_for_function("() => window.growlView.connected", timeout=10_000)
            sent = [make_groups(seq=seq, robot=p.keys.robot) for seq in range(10)]
            for msg in sent:
                p.session.put(p.keys.groups, groups.encode(msg))
                time.sleep(0.1)
            p.session.put(p.keys.groups, b"\x00 not msgpack")
            p.session.put(p.keys.camera_frame, b"\x00 not msgpack")
            p.session.put(p.keys.groups, groups.encode(make_groups(seq=10, robot=p.keys.robot)))
            page.wait_for_function("() => window.growlView.lastSeq === 10", timeout=10_000)
            page.wait_for_function(
                "() => { const s = window.growlView.status;"
                " return s && s.bad_payloads.groups === 1 && s.bad_payloads.camera === 1; }",
                timeout=5_000,
            )
            note = page.locator("#camera-note")
            assert note.is_visible()
            assert note.inner_text().startswith(f"camera image not available for robot {p.keys.robot}"), note.inner_text()
            assert "bad payloads: 1 groups, 1 camera" in page.inner_text("#counters")
            assert "2 bad payloads" in page.inner_text("#status-line")
            ids = page.eval_on_selector_all("#groups-list li[data-group-id]", "els => els.map(e => e.dataset.groupId)")
            assert ids == ["g7", "g9"]  # make_groups: g7 confirmed, g9 tentative
            browser.close()
        assert view.poll() is None, "the view server died on a bad payload"
    finally:
        p.stop_all()
