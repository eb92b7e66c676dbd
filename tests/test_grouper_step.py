"""The grouper's pure step, history and query parsing (no Zenoh)."""

from dataclasses import replace

import numpy as np
import pytest

from common.messages import groups as groups_msg
from common.messages.people import People, PersonEntry
from common.messages.trace import Stage
from common.scene import Frame
from services.grouper.estimator import GroupEstimator
from services.grouper.group_tracking import GroupTrackerParams
from services.grouper.history import GroupsHistory, QueryError, parse_query
from services.grouper.methods import make_method
from services.grouper.step_payload import GrouperStep


class PairsBelow(GroupEstimator):
    """Test double: people with x below 1 form one group; fixed pair probabilities."""

    name = "pairs-below"

    def predict(self, frame: Frame):
        return (tuple(p.id for p in frame.people if p.x < 1.0),)

    def pair_probabilities(self, frame: Frame):
        n = len(frame)
        m = np.full((n, n), 0.8)
        np.fill_diagonal(m, 0.0)
        return m


AT_ONCE = GroupTrackerParams(confirm_s=0.0)  # every group confirmed when first seen


def people_msg(points, seq=5, stamp_ns=1_000_000_000, robot="r1", ids=None) -> People:
    return People(
        robot,
        seq,
        stamp_ns,
        tuple(PersonEntry(ids[i] if ids else f"p{i}", x, y, t) for i, (x, y, t) in enumerate(points)),
        frame_id="robot",
        trace=(Stage("orientation", "o1", "", "1@h:1", 1, 2),),
    )


def test_step_builds_a_complete_groups_payload():
    step = GrouperStep("pairs-below", PairsBelow(), "9@h:3", clock=lambda: 1_050_000_000, tracking=AT_ONCE)
    out = step(people_msg([(0.0, 0.0, 0.0), (0.5, 0.0, 3.1), (3.0, 3.0, 0.0)]), received_ns=1_040_000_000)
    assert out.member_groups() == (("p0", "p1"),)
    g = out.groups[0]
    assert g.center == (0.25, 0.0) and g.confidence == pytest.approx(0.8)
    assert out.latency_ms == pytest.approx(50.0)
    assert out.seq == 5 and out.stamp_ns == 1_000_000_000 and len(out.people) == 3
    assert out.pair_ids == ("p0", "p1", "p2") and out.pair_probabilities.shape == (3, 3)
    assert [s.service for s in out.trace] == ["orientation", "grouper"]
    assert out.trace[-1].received_ns == 1_040_000_000 and out.trace[-1].incarnation == "9@h:3"
    assert out.model.method == "pairs-below" and out.model.sha256 == ""
    # and it survives the wire
    assert groups_msg.decode(groups_msg.encode(out)).member_groups() == (("p0", "p1"),)


def test_step_with_fewer_than_two_people_has_no_groups():
    step = GrouperStep("pairs-below", PairsBelow(), tracking=AT_ONCE)
    assert step(people_msg([]), 0).groups == ()
    assert step(people_msg([(0.0, 0.0, 0.0)], stamp_ns=2_000_000_000), 0).groups == ()


def test_step_with_a_real_baseline_follows_its_predictions():
    est = make_method("proximity", distance_m=1.0, tune=False)
    step = GrouperStep("proximity", est, tracking=AT_ONCE)
    msg = people_msg([(0.0, 0.0, 0.0), (0.6, 0.0, 3.1), (5.0, 5.0, 0.0), (5.5, 5.0, 3.1)])
    out = step(msg, 0)
    assert sorted(sorted(m) for m in out.member_groups()) == [["p0", "p1"], ["p2", "p3"]]
    assert "proximity" in out.model.model_id


def test_step_refuses_wrongly_shaped_probabilities():
    class Bad(PairsBelow):
        def pair_probabilities(self, frame):
            return np.zeros((1, 1))

    with pytest.raises(ValueError, match="shape"):
        GrouperStep("bad", Bad())(people_msg([(0, 0, 0), (0.5, 0, 0)]), 0)


def test_step_asks_the_method_once_per_frame_for_groups_and_probabilities():
    """GROWL scores a frame once for both; the step must not call predict and pair_probabilities apart."""
    calls = []

    class OnePass(PairsBelow):
        def predict(self, frame):
            raise AssertionError("the step called predict separately")

        def pair_probabilities(self, frame):
            raise AssertionError("the step called pair_probabilities separately")

        def predict_with_probabilities(self, frame):
            calls.append(frame.ids)
            return PairsBelow.predict(self, frame), PairsBelow.pair_probabilities(self, frame)

    out = GrouperStep("one-pass", OnePass(), tracking=AT_ONCE)(people_msg([(0.0, 0.0, 0.0), (0.5, 0.0, 3.1), (3.0, 3.0, 0.0)]), 0)
    assert calls == [["p0", "p1", "p2"]]
    assert out.member_groups() == (("p0", "p1"),) and out.groups[0].confidence == pytest.approx(0.8)


def _frames(step, points_by_frame, dt_s=0.1, robot="r1", ids=None):
    return [
        step(people_msg(points, seq=k, stamp_ns=1_000_000_000 + int(k * dt_s * 1e9), robot=robot, ids=ids), 0)
        for k, points in enumerate(points_by_frame)
    ]


def test_group_is_tentative_until_confirmed_then_keeps_its_id():
    step = GrouperStep("pairs-below", PairsBelow(), tracking=GroupTrackerParams(confirm_s=0.25, dropout_s=1.0))
    pts = [(0.0, 0.0, 0.0), (0.5, 0.0, 3.1), (3.0, 3.0, 0.0)]
    outs = _frames(step, [pts] * 5)
    assert [len(o.groups) for o in outs] == [0, 0, 0, 1, 1] and [len(o.tentative) for o in outs] == [1, 1, 1, 0, 0]
    ids = {o.tentative[0].id for o in outs[:3]} | {o.groups[0].id for o in outs[3:]}
    assert len(ids) == 1 and next(iter(ids)).startswith("g")
    assert outs[4].groups[0].first_seen_ns == 1_000_000_000 and outs[4].groups[0].age_s == pytest.approx(0.4)
    back = groups_msg.decode(groups_msg.encode(outs[1]))
    assert back.groups == () and back.tentative == outs[1].tentative


def test_group_id_survives_a_brief_miss_and_a_member_change():
    # holds off: a missed group is not published while it coasts, members are the frame's own (the holds
    # are tested in tests/test_group_tracker.py)
    no_holds = GroupTrackerParams(confirm_s=0.0, hold_s=0.0, member_hold_s=0.0)
    step = GrouperStep("pairs-below", PairsBelow(), tracking=no_holds)
    four = [(0.0, 0.0, 0.0), (0.5, 0.0, 3.1), (0.2, 0.5, 0.0), (0.3, -0.5, 0.0), (3.0, 3.0, 0.0)]
    apart = [(x + 5.0, y, t) for x, y, t in four]  # nobody below x = 1: no group this frame
    three = [*four[:3], (4.0, 0.0, 0.0), (3.0, 3.0, 0.0)]  # p3 walked off: 3 of 4 stay
    outs = _frames(step, [four, apart, three])
    assert outs[1].groups == ()
    assert outs[2].groups[0].id == outs[0].groups[0].id and outs[2].groups[0].members == ("p0", "p1", "p2")


def test_group_dissolves_after_dropout_and_a_new_one_gets_a_fresh_id():
    step = GrouperStep("pairs-below", PairsBelow(), tracking=GroupTrackerParams(confirm_s=0.0, dropout_s=0.15))
    pts = [(0.0, 0.0, 0.0), (0.5, 0.0, 3.1)]
    gone = [(5.0, 0.0, 0.0), (5.5, 0.0, 3.1)]
    outs = _frames(step, [pts, gone, gone, pts])
    assert outs[3].groups[0].id != outs[0].groups[0].id


def test_state_is_kept_per_robot():
    step = GrouperStep("pairs-below", PairsBelow(), tracking=GroupTrackerParams(confirm_s=0.15))
    pts = [(0.0, 0.0, 0.0), (0.5, 0.0, 3.1)]
    a = _frames(step, [pts] * 3, robot="a")
    b = _frames(step, [pts] * 3, robot="b")  # same stamps as a's: fine, another robot's clock
    assert set(step.robots) == {"a", "b"}
    assert a[2].groups and b[2].groups and a[2].groups[0].id != b[2].groups[0].id
    assert [len(o.groups) for o in b] == [0, 0, 1]  # b confirmed on its own frames, not a's


def test_a_frame_not_newer_than_the_last_is_refused_with_its_reason():
    step = GrouperStep("pairs-below", PairsBelow(), tracking=AT_ONCE)
    pts = [(0.0, 0.0, 0.0), (0.5, 0.0, 3.1)]
    step(people_msg(pts, stamp_ns=2_000_000_000), 0)
    with pytest.raises(ValueError, match="robot r1: frame stamp 1000000000 is not newer"):
        step(people_msg(pts, stamp_ns=1_000_000_000), 0)
    assert step(people_msg(pts, stamp_ns=2_100_000_000), 0).groups  # and it goes on


def test_temporal_step_holds_a_group_through_one_odd_frame():
    """With the temporal mode a one-frame split of a standing pair does not reach the groups."""

    class Flicker(PairsBelow):
        odd = False

        def link_probabilities(self, frame):
            m = np.full((len(frame), len(frame)), 0.1 if self.odd else 0.9)
            np.fill_diagonal(m, 0.0)
            return m

        threshold_used = 0.5

        class growl_config:
            grouping = "average"

    est = Flicker()
    single = GrouperStep("flicker", est, tracking=AT_ONCE)
    temporal = GrouperStep("flicker", est, tracking=AT_ONCE, temporal_time_constant_s=1.0)
    pts = [(0.0, 0.0, 0.0), (0.5, 0.0, 3.1)]
    for k in range(3):
        est.odd = k == 2
        stamp = 1_000_000_000 + k * 100_000_000
        s_out = single(people_msg(pts, k, stamp), 0)
        t_out = temporal(people_msg(pts, k, stamp), 0)
    assert len(t_out.groups) == 1 and t_out.groups[0].confidence > 0.5  # filtered: 0.9 and 0.1 mixed
    assert s_out.groups  # the single-frame path uses predict (x < 1), unaffected by link probabilities


def test_step_bounds_the_pair_matrix_above_the_dense_limit():
    step = GrouperStep("pairs-below", PairsBelow(), tracking=AT_ONCE)
    n = groups_msg.MAX_DENSE_PAIR_PEOPLE + 8
    out = step(people_msg([(float(k), 0.0, 0.0) for k in range(n)]), 0)
    assert out.pair_probabilities is None and out.pair_sparse is not None
    assert len(out.pair_sparse) == n * (n - 1) // 2  # every pair at 0.8 >= the floor
    assert groups_msg.decode(groups_msg.encode(out)).pair_sparse.p.tolist() == pytest.approx([0.8] * len(out.pair_sparse))


def test_history_keeps_the_most_recent():
    h = GroupsHistory(3)
    for i in range(5):
        h.add(bytes([i]))
    assert h.last(2) == [b"\x03", b"\x04"] and h.last(10) == [b"\x02", b"\x03", b"\x04"]


@pytest.mark.parametrize(("params", "expected"), [([], 1), ([("last", "7")], 7), ([("_anyke", ""), ("last", "2")], 2)])
def test_parse_query(params, expected):
    assert parse_query(params, 100) == expected


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ([("last", "x")], "integer"),
        ([("last", "0")], "between 1 and 100"),
        ([("last", "101")], "between"),
        ([("frame", "3")], "unknown query parameter 'frame'"),
    ],
)
def test_parse_query_rejects_with_reason(params, match):
    with pytest.raises(QueryError, match=match):
        parse_query(params, 100)


def test_per_frame_mode_keeps_no_state_and_publishes_at_once():
    """Offline scoring (services/pipeline) groups independent frames that may share a stamp."""
    step = GrouperStep("pairs-below", PairsBelow())
    pts = [(0.0, 0.0, 0.0), (0.5, 0.0, 3.1), (3.0, 3.0, 0.0)]
    a, b = step(people_msg(pts), 0), step(people_msg(pts), 0)
    assert a.groups == b.groups and a.groups[0].id == "0" and a.tentative == () and step.robots == {}
    with pytest.raises(ValueError, match="temporal mode needs tracking"):
        GrouperStep("pairs-below", PairsBelow(), temporal_time_constant_s=1.0)


def test_a_new_coordinate_frame_starts_fresh_tracks():
    step = GrouperStep("pairs-below", PairsBelow(), tracking=AT_ONCE)
    pts = [(0.0, 0.0, 0.0), (0.5, 0.0, 3.1)]
    first = step(people_msg(pts, stamp_ns=5_000_000_000), 0)
    other = step(replace(people_msg(pts, stamp_ns=1_000_000_000), frame_id="salsa_ps"), 0)  # older stamp: its own stream
    assert other.groups and other.groups[0].id != first.groups[0].id and step.robots["r1"].frame_id == "salsa_ps"
