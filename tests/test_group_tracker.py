"""Group tracks: stable ids under small member changes, new ids after large ones, confirmation, dropout, bad input."""

from dataclasses import replace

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
    tracker = GroupTracker(GroupTrackerParams(dropout_s=0.5, confirm_s=0.0))  # confirmed at once: dropout_s applies
    gid = tracker.update(stamp(0), [("a", "b", "c")]).groups[0].group_id
    for k in range(1, 6):  # unseen 0.1 .. 0.5 s: still there
        r = tracker.update(stamp(k), [])
        assert [g.group_id for g in r.groups] == [gid] and not r.dissolved
    r = tracker.update(stamp(3 + 2), [("a", "b", "c")])  # repeated stamp: skipped
    assert r.skipped
    r = tracker.update(stamp(6), [])  # 0.6 s unseen
    assert r.groups == () and r.dissolved == (gid,)
    r = tracker.update(stamp(7), [("a", "b", "c")])
    assert r.groups[0].group_id != gid
    # and one seen again within the dropout continues
    tracker = GroupTracker(GroupTrackerParams(dropout_s=0.5, confirm_s=0.0))
    gid = tracker.update(stamp(0), [("a", "b", "c")]).groups[0].group_id
    tracker.update(stamp(1), [])
    assert tracker.update(stamp(5), [("a", "b")]).groups[0].group_id == gid


def test_a_tentative_group_unseen_for_longer_than_tentative_dropout_s_dissolves():
    # A flickering pair (found every other frame) never becomes a group: its tentative track ends at
    # each gap, so it is never "seen over confirm_s".
    params = GroupTrackerParams(confirm_s=0.5, dropout_s=1.0, tentative_dropout_s=0.1)
    tracker = GroupTracker(params)
    ids = set()
    for k in range(20):
        r = tracker.update(stamp(k), [("a", "b")] if k % 3 == 0 else [])
        ids.update(g.group_id for g in r.groups)
        assert not r.confirmed()
    assert len(ids) == 7  # a new track at each sighting (k = 0, 3, ..., 18)
    tracker = GroupTracker(replace(params, tentative_dropout_s=1.0))  # the gaps bridged: confirmed at k = 6
    confirmed = [bool(tracker.update(stamp(k), [("a", "b")] if k % 3 == 0 else []).confirmed()) for k in range(8)]
    assert confirmed == [False] * 6 + [True] * 2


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


def confirmed_groups(result) -> dict[str, tuple[str, ...]]:
    """What a service publishes: confirmed tracks seen now or held."""
    return {g.group_id: g.members for g in result.groups if g.confirmed and g.published}


def test_a_confirmed_group_missed_for_a_frame_is_held_with_the_members_present():
    tracker = GroupTracker(GroupTrackerParams(confirm_s=0.5, hold_s=0.3, dropout_s=1.0))
    for k in range(6):
        r = tracker.update(stamp(k), [("t1", "t2", "t3")], present=["t1", "t2", "t3"])
    (gid,) = confirmed_groups(r)
    r = tracker.update(stamp(6), [], present=["t1", "t2", "t3"])  # the grouping method missed it
    assert confirmed_groups(r) == {gid: ("t1", "t2", "t3")} and r.groups[0].held and not r.groups[0].seen_now
    r = tracker.update(stamp(7), [], present=["t1", "t3"])  # t2 not in this frame: held without them
    assert confirmed_groups(r) == {gid: ("t1", "t3")}
    r = tracker.update(stamp(8), [], present=["t1"])  # one left: no group to hold
    assert confirmed_groups(r) == {}
    assert tracker.update(stamp(9), [], present=["t1", "t2", "t3"]).groups[0].published is False  # 0.4 s > hold_s
    r = tracker.update(stamp(10), [("t1", "t2", "t3")], present=["t1", "t2", "t3"])
    assert confirmed_groups(r) == {gid: ("t1", "t2", "t3")}  # within dropout_s: the same id


def test_a_held_group_never_shares_a_person_with_a_group_found_in_the_frame():
    tracker = GroupTracker(GroupTrackerParams(confirm_s=0.0, hold_s=1.0, member_hold_s=0.0, member_confirm_s=0.0))
    people = ["t1", "t2", "t3", "t4", "t5"]
    r = tracker.update(stamp(0), [("t1", "t2", "t3"), ("t4", "t5")], present=people)
    ids = {m: g for g, ms in confirmed_groups(r).items() for m in ms}
    r = tracker.update(stamp(1), [("t3", "t4", "t5")], present=people)  # t3 joins the pair (Jaccard 2/3)
    groups = confirmed_groups(r)
    assert groups == {ids["t4"]: ("t3", "t4", "t5"), ids["t1"]: ("t1", "t2")}  # the held trio without t3
    members = [m for ms in groups.values() for m in ms]
    assert len(members) == len(set(members))


def test_a_member_missing_for_a_frame_stays_a_member_for_member_hold_s():
    tracker = GroupTracker(GroupTrackerParams(confirm_s=0.5, member_hold_s=0.3, hold_s=0.0))
    people = ["t1", "t2", "t3", "t4"]
    for k in range(6):
        r = tracker.update(stamp(k), [("t1", "t2", "t3", "t4")], present=people)
    (gid,) = confirmed_groups(r)
    for k in (6, 7, 8):  # t4 found alone for 0.3 s: still a member
        r = tracker.update(stamp(k), [("t1", "t2", "t3")], present=people)
        assert confirmed_groups(r) == {gid: ("t1", "t2", "t3", "t4")}
    r = tracker.update(stamp(9), [("t1", "t2", "t3")], present=people)  # 0.4 s: let go
    assert confirmed_groups(r) == {gid: ("t1", "t2", "t3")}
    # a member the frame does not have is not held, and one in another confirmed group is not either
    tracker = GroupTracker(GroupTrackerParams(confirm_s=0.0, member_hold_s=1.0, hold_s=0.0, member_confirm_s=0.0))
    tracker.update(stamp(0), [("t1", "t2", "t3"), ("t5", "t6")], present=people + ["t5", "t6"])
    r = tracker.update(stamp(1), [("t1", "t2")], present=["t1", "t2", "t5", "t6"])
    assert sorted(confirmed_groups(r).values()) == [("t1", "t2")]  # t3 absent; (t5, t6) missed, no hold_s
    r = tracker.update(stamp(2), [("t1", "t2"), ("t3", "t5", "t6")], present=["t1", "t2", "t3", "t5", "t6"])
    assert sorted(confirmed_groups(r).values()) == [("t1", "t2"), ("t3", "t5", "t6")]


def test_a_pair_splitting_off_unconfirmed_does_not_take_members_from_a_confirmed_group():
    # GROWL splits a group of four into two pairs for a frame: the new pair is not confirmed, so the
    # four stay published whole while member_hold_s lasts.
    tracker = GroupTracker(GroupTrackerParams(confirm_s=0.5, member_hold_s=1.0, hold_s=1.0))
    people = ["t1", "t2", "t3", "t4"]
    for k in range(6):
        r = tracker.update(stamp(k), [("t1", "t2", "t3", "t4")], present=people)
    (gid,) = confirmed_groups(r)
    r = tracker.update(stamp(6), [("t1", "t2"), ("t3", "t4")], present=people)
    assert confirmed_groups(r) == {gid: ("t1", "t2", "t3", "t4")}
    (pair,) = [g for g in r.groups if not g.confirmed]  # seen, but its members are held: not published
    assert pair.seen_now and not pair.published and len(pair.members) < 2
    # the published groups and tentative ones never share a person (the groups payload refuses that)
    r = tracker.update(stamp(7), [("t1", "t2"), ("t3", "t4", "t5")], present=people + ["t5"])
    listed = [m for g in r.groups if g.published for m in g.members]
    assert len(listed) == len(set(listed)) and ("t5",) not in [g.members for g in r.groups if g.published]
    assert confirmed_groups(r) == {gid: ("t1", "t2", "t3", "t4")}


class ScriptedGrouping:
    """Test double for a grouping method: frame k's groups from a script (no probabilities)."""

    model_id = "scripted"
    sha256 = ""

    def __init__(self, script: list[list[tuple[str, ...]]]) -> None:
        self.script = script
        self.k = 0

    def predict_with_probabilities(self, frame):
        groups = self.script[min(self.k, len(self.script) - 1)]
        self.k += 1
        return tuple(groups), None


def test_grouper_payloads_with_holds_decode_and_keep_the_group_through_flicker():
    # A group of four for 1 s, then a pair splits off for a frame, one member drops out for a frame,
    # and the whole group is missed for a frame: the published partition stays the same and every
    # payload passes the decoder's checks (a person in at most one of groups + tentative).
    from common.messages import groups as groups_codec
    from common.messages.people import People, PersonEntry
    from services.grouper.step_payload import GrouperStep

    four = ("t1", "t2", "t3", "t4")
    script = [[four]] * 12 + [[("t1", "t2"), ("t3", "t4")], [("t1", "t2", "t3")], [], [four]]
    step = GrouperStep("scripted", ScriptedGrouping(script), tracking=GroupTrackerParams())
    people = tuple(PersonEntry(f"t{i}", float(i), 0.0, 0.0) for i in range(1, 6))
    published = []
    for k in range(len(script)):
        out = step(People("r1", k, stamp(k), people, source="test"), stamp(k))
        back = groups_codec.decode(groups_codec.encode(out))
        published.append({g.id: g.members for g in back.groups})
    confirmed_at = next(i for i, p in enumerate(published) if p)
    assert confirmed_at == round(GroupTrackerParams().confirm_s * 10)  # confirm_s at 10 fps
    assert all(p == published[confirmed_at] for p in published[confirmed_at:]), published
    assert list(published[-1].values()) == [four]


def test_a_moving_person_is_in_no_group_and_never_held():
    # GROWL groups a walker crossing close to a pair: the walker is dropped, the pair keeps its id,
    # and a confirmed member who starts walking away is neither in the group nor held in it.
    prm = GroupTrackerParams(confirm_s=0.0, member_confirm_s=0.0, max_member_speed_mps=0.5)
    tracker = GroupTracker(prm)
    people = ["t1", "t2", "t3", "t4"]
    r = tracker.update(stamp(0), [("t1", "t2", "t3")], present=people, speeds={"t1": 0.05, "t2": 0.1, "t3": 1.0})
    (gid,) = confirmed_groups(r)
    assert confirmed_groups(r) == {gid: ("t1", "t2")}
    r = tracker.update(stamp(1), [("t3", "t4")], present=people, speeds={"t3": 0.9, "t4": 1.1})  # two walkers side by side
    assert confirmed_groups(r) == {gid: ("t1", "t2")}  # the pair held; the walkers are no group
    r = tracker.update(stamp(2), [("t1", "t2", "t4")], present=people, speeds={"t1": 0.0, "t2": 0.0, "t4": 0.2})
    assert confirmed_groups(r) == {gid: ("t1", "t2", "t4")}
    r = tracker.update(stamp(3), [("t1", "t2")], present=people, speeds={"t1": 0.0, "t2": 0.0, "t4": 0.8})
    assert confirmed_groups(r) == {gid: ("t1", "t2")}  # t4 walks off: member_hold_s does not keep them
    # 0 turns the rule off; a person missing from speeds, or with a non-finite speed, stands
    tracker = GroupTracker(replace(prm, max_member_speed_mps=0.0))
    assert list(confirmed_groups(tracker.update(stamp(0), [("t1", "t3")], speeds={"t3": 5.0})).values()) == [("t1", "t3")]
    tracker = GroupTracker(prm)
    r = tracker.update(stamp(0), [("t1", "t3")], speeds={"t3": float("nan")})
    assert list(confirmed_groups(r).values()) == [("t1", "t3")]


def test_a_group_out_of_view_keeps_its_id_and_is_published_again_at_once():
    prm = GroupTrackerParams(confirm_s=0.5, dropout_s=1.0, absent_dropout_s=10.0, member_confirm_s=0.0)
    tracker = GroupTracker(prm)
    trio = ["t1", "t2", "t3"]
    for k in range(6):
        r = tracker.update(stamp(k), [tuple(trio)], present=trio)
    (gid,) = confirmed_groups(r)
    # the robot turns: t1 leaves the view first, then the others; 5 s without them (> dropout_s)
    r = tracker.update(stamp(6), [("t2", "t3")], present=["t2", "t3"])
    assert confirmed_groups(r) == {gid: ("t2", "t3")}
    for k in range(7, 57):
        r = tracker.update(stamp(k), [], present=["t9"])
    assert gid in {g.group_id for g in r.groups} and not confirmed_groups(r)  # kept, not published
    # back in view, t2 still out of it: (t1, t3) continues the trio ({t2, t3} + t1 away: Jaccard 2/3)
    r = tracker.update(stamp(57), [("t1", "t3")], present=["t1", "t3", "t9"])
    assert confirmed_groups(r) == {gid: ("t1", "t3")}
    # while its members are in the frame but not grouped, dropout_s applies as before
    for k in range(58, 69):
        r = tracker.update(stamp(k), [], present=["t1", "t3"])
    assert gid not in {g.group_id for g in r.groups}
    # and beyond absent_dropout_s out of view the track ends too
    tracker = GroupTracker(prm)
    for k in range(6):
        r = tracker.update(stamp(k), [("t1", "t2")], present=["t1", "t2"])
    (gid,) = confirmed_groups(r)
    for k in range(6, 100):  # last seen at stamp 5: 9.4 s out of view
        r = tracker.update(stamp(k), [], present=[])
    assert gid in {g.group_id for g in r.groups}
    r = tracker.update(stamp(108), [("t1", "t2")], present=["t1", "t2"])
    assert gid not in {g.group_id for g in r.groups}


def test_a_newcomer_joins_a_confirmed_group_after_member_confirm_s():
    prm = GroupTrackerParams(confirm_s=0.5, member_confirm_s=0.3, member_hold_s=0.0, hold_s=0.0)
    tracker = GroupTracker(prm)
    people = ["t1", "t2", "t3", "t4"]
    for k in range(6):
        r = tracker.update(stamp(k), [("t1", "t2")], present=people)
    (gid,) = confirmed_groups(r)
    r = tracker.update(stamp(6), [("t1", "t2", "t3")], present=people)  # a passer-by, for one frame
    assert confirmed_groups(r) == {gid: ("t1", "t2")}
    r = tracker.update(stamp(7), [("t1", "t2")], present=people)
    for k in (8, 9, 10):  # t4 joins: found with the pair for 0.0, 0.1, 0.2 s
        r = tracker.update(stamp(k), [("t1", "t2", "t4")], present=people)
        assert confirmed_groups(r) == {gid: ("t1", "t2")}
    r = tracker.update(stamp(11), [("t1", "t2", "t4")], present=people)  # 0.3 s
    assert confirmed_groups(r) == {gid: ("t1", "t2", "t4")}
    # a track not yet confirmed takes the frame's members as they are
    tracker = GroupTracker(prm)
    tracker.update(stamp(0), [("t1", "t2")], present=people)
    r = tracker.update(stamp(1), [("t1", "t2", "t3")], present=people)
    assert [g.members for g in r.groups if g.seen_now] == [("t1", "t2", "t3")]


def test_at_a_low_frame_rate_a_group_seen_every_frame_is_confirmed():
    # 4 fps: the gap between frames (0.25 s) is longer than tentative_dropout_s (0.1 s), and a group
    # found in every frame must still continue its track and be confirmed after confirm_s.
    tracker = GroupTracker(GroupTrackerParams(confirm_s=0.5, tentative_dropout_s=0.1))
    published = []
    for k in range(5):
        r = tracker.update(stamp(0) + k * 250_000_000, [("t1", "t2")], present=["t1", "t2"])
        published.append(confirmed_groups(r))
    assert [bool(p) for p in published] == [False, False, True, True, True]
    assert len({g for p in published for g in p}) == 1


def test_a_newcomer_never_waits_longer_than_a_new_group():
    # confirm_s 0 publishes a group at once; a newcomer to it joins at once too (member_confirm_s capped)
    tracker = GroupTracker(GroupTrackerParams(confirm_s=0.0, member_confirm_s=0.2))
    (gid,) = confirmed_groups(tracker.update(stamp(0), [("t1", "t2")]))
    assert confirmed_groups(tracker.update(stamp(1), [("t1", "t2", "t3")])) == {gid: ("t1", "t2", "t3")}


def test_a_tentative_group_missed_for_a_frame_ends_at_any_frame_rate():
    for step_ns in (100_000_000, 250_000_000):  # 10 and 4 fps
        tracker = GroupTracker(GroupTrackerParams(confirm_s=0.5, tentative_dropout_s=0.1))
        first = ids_by_members(tracker.update(stamp(0), [("t1", "t2")]))
        tracker.update(stamp(0) + step_ns, [])  # missed once: still alive after this frame at 10 fps
        again = ids_by_members(tracker.update(stamp(0) + 2 * step_ns, [("t1", "t2")]))
        assert again[("t1", "t2")] != first[("t1", "t2")], step_ns
