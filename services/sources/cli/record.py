"""``python -m services.sources record --out FILE.mcap [--duration S] [--robot R]``.

Subscribes one robot's camera frames, detections, people and groups and writes them to one MCAP
file as ROS 2 messages (topics: ``services/sources/recording.py``); ``--out`` without the ``.mcap``
suffix writes a rosbag2 directory instead. MCAP chunks are zstd-compressed unless ``--compression
none``. Subscriber callbacks only queue the payload bytes; one
writer thread converts and writes them, so a slow disk never stalls Zenoh. A payload that does not
decode is counted and skipped; a full queue (writer far behind) drops the newest payload and counts
it. Stops after ``--duration`` or on SIGINT/SIGTERM, then writes what is queued and finishes the
file (summary and index), which gets its final name only then. Prints one summary line.
"""

from __future__ import annotations

import argparse
import collections
import logging
import queue
import threading
import time
from pathlib import Path
from typing import Any

from common.runtime.rate_log import RateLimitedLog
from common.runtime.service import setup_logging
from common.runtime.service_args import add_service_arguments, keys_from_args
from common.runtime.zenoh_config import open_session, settings_from_args

log = logging.getLogger("growl.record")
_STOP = object()  # the writer thread's end-of-input marker


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, type=Path, help="FILE.mcap (one MCAP file) or DIR (a rosbag2 directory)")
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds (default: on SIGINT/SIGTERM)")
    parser.add_argument(
        "--queue", type=int, default=256, help="payloads queued for the writer before new ones are dropped (default %(default)s)"
    )
    parser.add_argument(
        "--compression", choices=("zstd", "none"), default="zstd", help="MCAP chunk compression (default %(default)s)"
    )
    add_service_arguments(parser)


class Recorder:
    """The queue between the Zenoh callbacks and the writer thread, and the counters."""

    def __init__(self, recording: Any, topics: Any, capacity: int) -> None:
        self.recording = recording
        self.topics = topics
        self.queue: queue.Queue[Any] = queue.Queue(maxsize=capacity)
        self.counts: collections.Counter[str] = collections.Counter()
        self.failure: BaseException | None = None
        self.failed = threading.Event()
        self._lock = threading.Lock()
        self._log = RateLimitedLog(log, interval_s=5.0)
        self._thread = threading.Thread(target=self._write_all, name="record-writer", daemon=True)
        self._thread.start()

    def callback(self, kind: str, key: str) -> Any:
        """A subscriber callback that queues ``(kind, key, bytes, received_ns)``, nothing more."""

        def on_sample(sample: Any) -> None:
            try:
                self.queue.put_nowait((kind, key, sample.payload.to_bytes(), time.time_ns()))
            except queue.Full:
                self._count(f"dropped_{kind}")

        return on_sample

    def _write_all(self) -> None:
        from common.messages.codec import MessageError
        from common.ros.types import RosMessageError
        from services.sources.recording import product_records

        while True:
            item = self.queue.get()
            if item is _STOP:
                return
            kind, key, data, received_ns = item
            try:
                records = product_records(kind, data, key, self.topics)
            except (MessageError, RosMessageError) as exc:
                self._reject(kind, str(exc))
                continue
            except Exception as exc:  # a converter bug a strange payload found: that payload only is lost
                self._reject(kind, f"{key}: conversion failed ({type(exc).__name__}: {str(exc)[:200]})")
                continue
            try:
                for record in records:
                    self.recording.write(record, received_ns)
            except Exception as exc:  # the file cannot be written (disk full...): stop recording, say why
                self.failure = exc
                self.failed.set()
                return
            self._count(kind)

    def _count(self, counter: str) -> None:
        with self._lock:
            self.counts[counter] += 1

    def _reject(self, kind: str, why: str) -> None:
        self._count(f"rejected_{kind}")
        self._log.warning(f"rejected {kind}", f"skipped a {kind} payload: {why}")

    def finish(self, timeout_s: float = 60.0) -> None:
        """Write what is queued, then stop the writer thread."""
        self.queue.put(_STOP)
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            raise RuntimeError(f"the recording writer did not finish the queue within {timeout_s:.0f} s")


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from common.cli import UserError
    from services.sources.pacing import stop_on_signals
    from services.sources.recording import KINDS, McapRecording, RecordTopics

    if args.duration is not None and not args.duration > 0:
        raise UserError(f"--duration must be > 0 seconds, got {args.duration}")
    if args.queue < 1:
        raise UserError(f"--queue must be >= 1, got {args.queue}")
    keys = keys_from_args(args)
    key_of = {"camera": keys.camera_frame, "detections": keys.detections, "people": keys.people, "groups": keys.groups}
    try:
        recording = McapRecording(args.out, compress=args.compression == "zstd")
    except OSError as exc:  # the output exists, or its folder does not: before anything is subscribed
        raise UserError(f"--out: {exc}") from None
    stop = stop_on_signals()
    recorder = Recorder(recording, RecordTopics(keys.robot), args.queue)
    started = time.monotonic()
    try:
        with open_session(settings_from_args(args)) as session:
            subs = [session.declare_subscriber(key_of[kind], recorder.callback(kind, key_of[kind])) for kind in KINDS]
            log.info("recording %s to %s", ", ".join(key_of[k] for k in KINDS), args.out)
            end = None if args.duration is None else started + args.duration
            while not stop.is_set() and not recorder.failed.is_set():
                left = 0.5 if end is None else min(0.5, end - time.monotonic())
                if left <= 0:
                    break
                stop.wait(left)
            for sub in subs:
                sub.undeclare()
        recorder.finish()
        if recorder.failure is not None:
            raise UserError(f"could not write {args.out}: {type(recorder.failure).__name__}: {recorder.failure}")
    except BaseException:
        recording.abort()
        raise
    path = recording.close()
    seconds = time.monotonic() - started
    counts = recorder.counts
    size = path.stat().st_size if path.is_file() else sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    problems = {k: v for k, v in sorted(counts.items()) if k.startswith(("rejected", "dropped"))}
    if not any(counts[k] for k in KINDS) and not problems:  # an empty file is kept, but say why it may be empty
        log.warning(
            "nothing arrived on %s in %.1f s: is the pipeline running, on the router %s and namespace %s?",
            ", ".join(key_of[k] for k in KINDS),
            seconds,
            args.connect,
            keys.namespace,
        )
    print(
        f"recorded {', '.join(f'{counts[k]} {k}' for k in KINDS)} payloads ({recording.messages} messages, "
        f"{size / 1e6:.1f} MB, {seconds:.1f} s) to {path}" + (f"; skipped {problems}" if problems else ""),
        flush=True,
    )
    return 0
