"""The grouper's pure step, history and query parsing (no Zenoh)."""

import numpy as np
import pytest

from common.messages import groups as groups_msg
from common.messages.people import People, PersonEntry
from common.messages.trace import Stage
from common.scene import Frame
from services.grouper.estimator import GroupEstimator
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


def people_msg(points, seq=5) -> People:
    return People(
        "r1",
        seq,
        1_000_000_000,
        tuple(PersonEntry(f"p{i}", x, y, t) for i, (x, y, t) in enumerate(points)),
        frame_id="robot",
        trace=(Stage("orientation", "o1", "", "1@h:1", 1, 2),),
    )


def test_step_builds_a_complete_groups_payload():
    step = GrouperStep("pairs-below", PairsBelow(), "9@h:3", clock=lambda: 1_050_000_000)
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
    step = GrouperStep("pairs-below", PairsBelow())
    assert step(people_msg([]), 0).groups == ()
    assert step(people_msg([(0.0, 0.0, 0.0)]), 0).groups == ()


def test_step_with_a_real_baseline_follows_its_predictions():
    est = make_method("proximity", distance_m=1.0, tune=False)
    step = GrouperStep("proximity", est)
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

    out = GrouperStep("one-pass", OnePass())(people_msg([(0.0, 0.0, 0.0), (0.5, 0.0, 3.1), (3.0, 3.0, 0.0)]), 0)
    assert calls == [["p0", "p1", "p2"]]
    assert out.member_groups() == (("p0", "p1"),) and out.groups[0].confidence == pytest.approx(0.8)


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
