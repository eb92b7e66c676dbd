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

import pytest

from benchmarks.live_view_probe import ModeRun, ProbeError, chromium_path, probe

pytestmark = pytest.mark.slow
FRAMES = 100  # 10 s of the demo at 10 fps


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> ModeRun:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        pytest.fail("playwright is not installed: the live view's browser test needs the test extra (pip install '.[test]')")
    try:
        chromium_path()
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
