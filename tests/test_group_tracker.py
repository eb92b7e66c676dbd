"""Group tracks: stable ids under small member changes, new ids after large ones, confirmation, dropout, bad input."""

import numpy as np
import pytest

from services.grouper.group_tracking import GroupTracker, GroupTrackerParams, jaccard_matrix

STEP_NS = 100_000_000  # 10 fps


def stamp(k: int) -> int:
    return 1_700_000_000_000_000_000 + k * STEP_NS


def ids_by_members(result) -> dict[tuple[str, ...], str]:
    return {g.members: g.group_id for g in result.groups if g.seen_now}


def test_jaccard_matrix_worked_example():
    a = [frozenset({"t1", "t2", "t3"}), frozenset({"t4", "t5"})]
    b = [frozenset({"t1", "t2"}), frozenset({"t4", "t6"}), frozenset({"t7", "t8"})]
    np.testing.assert_allclose(jaccard_matrix(a, b), [[2 / 3, 0, 0], [0, 1 / 3, 0]])


def test_group_id_survives_a_one_member_change_and_frame_order():
    tracker = GroupTracker()
    r = tracker.update(stamp(0), [("t1", "t2", "t3", "t4"), ("t5", "t6", "t7")])
    first = ids_by_members(r)
    g4, g3 = first[("t1", "t2", "t3", "t4")], first[("t5", "t6", "t7")]
    # next frame: listed in the other order, the four lose t4 (Jaccard 3/4), the three swap t7 for t8 (2/4)
    r = tracker.update(stamp(1), [("t5", "t6", "t8"), ("t3", "t2", "t1")])
    now = ids_by_members(r)
    assert now == {("t1", "t2", "t3"): g4, ("t5", "t6", "t8"): g3}
    assert [g.input_index for g in r.groups] == [1, 0]


def test_a_large_member_change_gives_a_new_id():
    tracker = GroupTracker()
    old = ids_by_members(tracker.update(stamp(0), [("t1", "t2"), ("t3", "t4", "t5", "t6")]))
    r = tracker.update(stamp(1), [("t1", "t9"), ("t3", "t4", "t7", "t8")])  # Jaccard 1/3 and 2/6 < 0.5
    new = ids_by_members(r)
    assert not set(new.values()) & set(old.values())
    assert len(set(new.values())) == 2
    # the old tracks are not dissolved yet: unseen for less than dropout_s, a brief miss
    assert {g.group_id for g in r.groups if not g.seen_now} == set(old.values())


def test_confirmation_after_confirm_s_seen():
    tracker = GroupTracker(GroupTrackerParams(confirm_s=0.5))
    confirmed = [tracker.update(stamp(k), [("a", "b")]).groups[0].confirmed for k in range(8)]
    assert confirmed == [False] * 5 + [True] * 3  # first seen at k=0, 0.5 s seen at k=5
    r = tracker.update(stamp(8), [])
    assert r.groups[0].confirmed and not r.groups[0].seen_now  # sticky while briefly missed
    assert r.groups[0].first_seen_ns == stamp(0) and r.groups[0].last_seen_ns == stamp(7)
    assert r.groups[0].age_s == pytest.approx(0.8) and len(r.confirmed()) == 1


def test_brief_miss_keeps_the_id_and_dropout_dissolves():
    tracker = GroupTracker(GroupTrackerParams(dropout_s=0.5))
    gid = tracker.update(stamp(0), [("a", "b", "c")]).groups[0].group_id
    for k in range(1, 6):  # unseen 0.1 .. 0.5 s: still there
        r = tracker.update(stamp(k), [])
        assert [g.group_id for g in r.groups] == [gid] and not r.dissolved
    r = tracker.update(stamp(3 + 2), [("a", "b", "c")])  # repeated stamp: skipped
    assert r.skipped
    r = tracker.update(stamp(6), [])  # 0.6 s unseen
    assert r.groups == () and r.dissolved == (gid,)
    r = tracker.update(stamp(7), [("a", "b", "c")])
    assert r.groups[0].group_id != gid and not r.groups[0].confirmed
    # and one seen again within the dropout continues
    tracker = GroupTracker(GroupTrackerParams(dropout_s=0.5))
    gid = tracker.update(stamp(0), [("a", "b", "c")]).groups[0].group_id
    tracker.update(stamp(1), [])
    assert tracker.update(stamp(5), [("a", "b")]).groups[0].group_id == gid


def test_bad_input_older_frame_time_jump_and_malformed_groups():
    tracker = GroupTracker()
    before = tracker.update(stamp(5), [("a", "b")])
    r = tracker.update(stamp(4), [("c", "d")])
    assert r.skipped and r.groups == before.groups and "older" in r.reasons[0] and "skipped" in r.reasons[0]
    assert "not an integer" in tracker.update("5", [("a", "b")]).reasons[0]  # type: ignore[arg-type]
    r = tracker.update(stamp(5 + 21), [("a", "b")])  # 2.1 s later > max_time_jump_s = 2
    assert r.dissolved == (before.groups[0].group_id,) and "group tracks reset" in r.reasons[0]
    assert r.groups[0].group_id != before.groups[0].group_id
    r = tracker.update(stamp(27), [("x",), ("a", "a", "b"), ("b", "c"), "pq", [1, 2]])
    assert [g.members for g in r.groups] == [("a", "b")]
    text = "\n".join(r.reasons)
    assert len(r.reasons) == 5
    for needle in (
        "group 0: fewer than two distinct members",
        "group 1: repeated member ids",
        "group 2: member(s) ['b'] already in group 1",
        "group 3: not a sequence",
        "group 4: member ids must be strings",
    ):
        assert needle in text
    assert "frame treated as empty" in tracker.update(stamp(28), 7).reasons[0]  # type: ignore[arg-type]


def test_params_are_validated_by_name():
    with pytest.raises(ValueError, match=r"GroupTrackerParams\.min_jaccard"):
        GroupTrackerParams(min_jaccard=0.0)
    with pytest.raises(ValueError, match=r"GroupTrackerParams\.dropout_s"):
        GroupTrackerParams(dropout_s=-1.0)


def test_numpy_integer_stamps_are_stamps():
    tracker = GroupTracker()
    r = tracker.update(np.int64(stamp(0)), [("a", "b")])
    assert not r.skipped and r.groups[0].first_seen_ns == stamp(0) and type(r.groups[0].first_seen_ns) is int
    assert tracker.update(np.int64(stamp(0)), [("a", "b")]).skipped
