"""The grouper's ``?last=N`` history: bounded by count and by bytes, and kept across a restart in a
file that is written atomically and ignored (with a warning) when it is corrupt or foreign."""

from __future__ import annotations

import logging

import msgpack
import pytest

from common.messages import groups
from common.messages.groups import GroupModel, Groups
from common.messages.people import PersonEntry
from services.grouper.history import GroupsHistory
from services.grouper.history_store import FRAMING_BYTES, SCHEMA, HistoryStore, history_path, robot_history


def payload(seq: int, robot: str = "r1", people: int = 2) -> bytes:
    ppl = tuple(PersonEntry(f"p{i}", float(i), 0.0, 0.0) for i in range(people))
    msg = Groups(robot, seq, 1_000 + seq, ppl, (), GroupModel("proximity", "prox", ""), 1.0)
    return groups.encode(msg)


def seqs(items: list[bytes]) -> list[int]:
    return [groups.decode(p).seq for p in items]


def test_count_bound_keeps_the_newest():
    h = GroupsHistory(capacity=3)
    for seq in range(10):
        h.add(payload(seq))
    assert seqs(h.last(100)) == [7, 8, 9]
    assert seqs(h.last(1)) == [9]


def test_byte_bound_evicts_oldest_but_keeps_the_newest():
    small = payload(0)
    h = GroupsHistory(capacity=100, max_bytes=3 * len(small))
    for seq in range(10):
        h.add(payload(seq))
    assert len(h) == 3 and h.nbytes <= 3 * len(small)
    big = payload(10, people=200)  # alone over the bound: still the answer to ?last=1
    assert len(big) > h.max_bytes
    h.add(big)
    assert seqs(h.last(100)) == [10] and h.nbytes == len(big)
    h.add(payload(11))
    assert seqs(h.last(100)) == [11]


def test_history_survives_a_restart(tmp_path):
    first = robot_history("r1", 5, tmp_path)
    for seq in range(8):
        first.add(payload(seq))
    first.flush()
    again = robot_history("r1", 5, tmp_path)
    assert seqs(again.last(5)) == [3, 4, 5, 6, 7]
    assert not list(tmp_path.glob(".*tmp")), "the temporary file of the atomic write is left behind"


def test_saves_are_throttled_but_the_first_is_immediate(tmp_path):
    store = HistoryStore(tmp_path / "h", "r1", 1 << 20, interval_s=60.0)
    h = GroupsHistory(10, 1 << 20, store)
    for seq in range(5):
        h.add(payload(seq))
    assert store.saves == 1  # the first add; the next ones wait for the interval
    assert seqs(HistoryStore(tmp_path / "h", "r1", 1 << 20).load()) == [0]
    h.flush()
    assert seqs(HistoryStore(tmp_path / "h", "r1", 1 << 20).load()) == [0, 1, 2, 3, 4]


def test_the_file_holds_only_what_fits_in_its_byte_bound(tmp_path):
    one = len(payload(0))
    store = HistoryStore(tmp_path / "h", "r1", 2 * one)
    store.save([payload(s) for s in range(6)])
    assert (tmp_path / "h").stat().st_size <= 2 * one + FRAMING_BYTES
    assert seqs(store.load()) == [4, 5]


def write(path, obj) -> None:
    path.write_bytes(msgpack.packb(obj, use_bin_type=True))


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (b"\xc1\xc1 not msgpack", "not a msgpack file"),
        (b"", "not a msgpack file"),
        ({"schema": "something.else", "v": 1, "robot": "r1", "items": []}, "schema 'something.else'"),
        ({"schema": SCHEMA, "v": True, "robot": "r1", "items": []}, "version True"),
        ({"schema": SCHEMA, "v": 1, "robot": "other", "items": []}, "robot 'other'"),
        ({"schema": SCHEMA, "v": 1, "robot": "r1", "items": "abc"}, "list of groups payloads"),
        ({"schema": SCHEMA, "v": 1, "robot": "r1", "items": [b"garbage"]}, "items[0]"),
        ({"schema": SCHEMA, "v": 1, "robot": "r1", "items": [payload(1, robot="r2")]}, "groups of robot 'r2'"),
        ([1, 2, 3], "schema 'list'"),
    ],
)
def test_a_corrupt_or_foreign_file_is_reported_and_ignored(tmp_path, caplog, content, reason):
    path = history_path(tmp_path, "r1")
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        write(path, content)
    with caplog.at_level(logging.WARNING, logger="growl.grouper"):
        h = robot_history("r1", 10, tmp_path)
    assert len(h) == 0
    assert any(reason in r.getMessage() and str(path) in r.getMessage() for r in caplog.records), caplog.text
    h.add(payload(3))  # and the next save replaces it with a good one
    assert seqs(robot_history("r1", 10, tmp_path).last(10)) == [3]


def test_an_oversized_file_is_not_read(tmp_path, caplog):
    path = history_path(tmp_path, "r1")
    path.write_bytes(b"\0" * (1000 + FRAMING_BYTES + 1))
    with caplog.at_level(logging.WARNING, logger="growl.grouper"):
        h = robot_history("r1", 10, tmp_path, max_bytes=1000)
    assert len(h) == 0 and "> limit" in caplog.text


def test_an_unwritable_folder_is_reported_not_raised(tmp_path, caplog):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    h = robot_history("r1", 10, blocker / "sub")  # a folder below a file cannot be created
    with caplog.at_level(logging.WARNING, logger="growl.grouper"):
        h.add(payload(1))
    assert seqs(h.last(1)) == [1] and "could not save" in caplog.text
