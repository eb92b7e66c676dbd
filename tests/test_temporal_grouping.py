"""The causal temporal mode: streams, the pair filter, the stream object, selection on validation only."""

import numpy as np
import pytest

from common.scene import Frame, Person
from services.grouper.estimator import GroupEstimator
from services.grouper.evaluation import evaluate
from services.grouper.methods import make_method
from services.grouper.temporal.frame_scores import FrameScorer, co_membership
from services.grouper.temporal.pair_filter import PairFilter, check_memory
from services.grouper.temporal.selection import choose_memory, run_streams
from services.grouper.temporal.stream import TemporalGrouping
from services.grouper.temporal.streams import sequence_of, split_streams
from services.grouper.temporal.switching_filter import SwitchingPairFilter


class FlickerGROWL(GroupEstimator):
    """GROWL-like double: pair (a, b) scores 0.9, except on frames named in ``odd`` where it scores 0.2."""

    name = "flicker"

    def __init__(self, odd: tuple[str, ...] = ()) -> None:
        self.odd = odd

    threshold_used = 0.5

    class growl_config:
        grouping = "average"

    def link_probabilities(self, frame: Frame) -> np.ndarray:
        m = np.zeros((len(frame), len(frame)))
        ids = frame.ids
        if "a" in ids and "b" in ids:
            i, j = ids.index("a"), ids.index("b")
            m[i, j] = m[j, i] = 0.2 if frame.frame in self.odd else 0.9
        return m

    def predict(self, frame: Frame):
        return FrameScorer(self).cut(frame.ids, self.link_probabilities(frame))


def frame(name: str, ids=("a", "b", "c"), truth=(("a", "b"),)) -> Frame:
    people = tuple(Person(pid, float(k), 0.0, 0.0) for k, pid in enumerate(ids))
    return Frame(name, people, tuple(g for g in truth if all(m in ids for m in g)))


def test_sequences_and_streams_break_on_sequence_and_file_gaps():
    assert sequence_of("seq1_17") == "seq1" and sequence_of("ps_3.2") == "ps" and sequence_of("1275403283") == ""
    fs = [frame(n) for n in ("seq1_1", "seq1_2", "seq2_1", "seq2_2", "seq2_3")]
    assert [[f.frame for f in s] for s in split_streams(fs)] == [["seq1_1", "seq1_2"], ["seq2_1", "seq2_2", "seq2_3"]]
    positions = {id(f): k for k, f in enumerate(fs)}
    picked = [fs[2], fs[4]]  # not consecutive in the file: two streams
    assert len(split_streams(picked, positions)) == 2 and len(split_streams(picked)) == 1


def test_pair_filter_mixes_the_past_and_restarts_new_people():
    f = PairFilter()
    first = np.array([[0, 1.0], [1.0, 0]])
    assert np.array_equal(f.update(["a", "b"], first, 0.5), first)
    out = f.update(["b", "a", "c"], np.zeros((3, 3)), 0.5)  # order changed, c is new
    assert out[0, 1] == pytest.approx(0.5) and out[1, 0] == pytest.approx(0.5)
    cur = np.zeros((3, 3))
    cur[0, 2] = cur[2, 0] = 0.8
    out = f.update(["b", "a", "c"], cur, 0.5)
    assert out[0, 2] == pytest.approx(0.4)  # b-c had one frame of history at 0
    out = f.update(["a", "c"], np.full((2, 2), 0.6), 0.9)
    assert out[0, 1] == pytest.approx(0.9 * 0.0 + 0.1 * 0.6)
    with pytest.raises(ValueError, match="repeat"):
        f.update(["a", "a"], np.zeros((2, 2)), 0.5)
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        check_memory(1.0)


def test_memory_zero_is_the_single_frame_method():
    est = make_method("proximity", distance_m=1.2, tune=False)
    rng = np.random.default_rng(1)
    frames = [Frame(f"s_{k}", tuple(Person(f"p{i}", *rng.uniform(0, 4, 2), 0.0) for i in range(6))) for k in range(10)]
    assert run_streams(est, [frames], 0.0) == [est.predict(f) for f in frames]
    growl_like = FlickerGROWL(odd=("s_3",))
    fs = [frame(f"s_{k}") for k in range(6)]
    assert run_streams(growl_like, [fs], 0.0) == [growl_like.predict(f) for f in fs]


def test_temporal_grouping_is_causal():
    est = FlickerGROWL(odd=("s_3",))
    fs = [frame(f"s_{k}") for k in range(6)]
    before = TemporalGrouping(est, 0.7).run(fs)
    changed = fs[:4] + [frame("s_4", ids=("a", "c")), frame("s_5", ids=("c",))]
    after = TemporalGrouping(est, 0.7).run(changed)
    assert before[:4] == after[:4]  # what comes later never changes an earlier frame
    assert before[3] == (("a", "b"),)  # the odd frame is held by the past
    assert est.predict(fs[3]) == ()


def test_memory_is_chosen_on_validation_streams_ties_to_the_smaller():
    flicker = FlickerGROWL(odd=("v_2", "v_5"))
    val = [frame(f"v_{k}") for k in range(8)]
    memory, table = choose_memory(flicker, [val])
    assert memory > 0 and table[f"{memory:g}"] == 1.0 and table["0"] < 1.0
    steady = FlickerGROWL()
    memory, table = choose_memory(steady, [val])
    assert memory == 0.0 and set(table.values()) == {1.0}


def test_a_new_person_does_not_inherit_history():
    est = FlickerGROWL(odd=("s_2",))
    fs = [frame("s_0"), frame("s_1"), frame("s_2", ids=("a", "b", "c"))]
    # b leaves for a frame: back in s_2, b-a restarts without history, so the odd score stands
    fs[1] = frame("s_1", ids=("a", "c"))
    assert TemporalGrouping(est, 0.9).run(fs)[2] == ()


def test_co_membership_cut_for_methods_without_probabilities():
    m = co_membership(["a", "b", "c"], [("a", "c")])
    assert m[0, 2] == m[2, 0] == 1.0 and m[0, 1] == 0.0 and m[0, 0] == 0.0
    scorer = FrameScorer(make_method("proximity", distance_m=1.0, tune=False))
    assert not scorer.probabilistic
    assert scorer.cut(["a", "b", "c"], m * 0.6) == (("a", "c"),)
    assert scorer.cut(["a", "b", "c"], m * 0.4) == ()


def test_evaluate_temporal_scores_the_same_models_beside_single_frames():
    rng = np.random.default_rng(2)
    frames = []
    for k in range(40):
        a = rng.normal(0, 0.05, 2)
        people = (
            Person("1", 0.0 + a[0], 0.0, 0.0),
            Person("2", 0.7, 0.0 + a[1], np.pi),
            Person("3", 4.0, 4.0, 0.0),
            Person("4", 4.6, 4.0, np.pi),
        )
        frames.append(Frame(f"q_{k}", people, (("1", "2"), ("3", "4"))))
    result = evaluate("proximity", frames, "folds5", temporal=True)
    assert result["temporal"] and "temporal_summary" in result
    for run in result["runs"]:
        t = run["temporal"]
        assert set(t["validation_f1_by_memory"]) >= {"0", "0.9"} and t["test_streams"] == 1
        assert t["filtered"] == "co-membership"
        assert t["scores"]["T=2/3"]["f1"] == pytest.approx(1.0)
    # the middle folds' validation is half a fold on each side of the test fold: two streams
    assert [r["temporal"]["validation_streams"] for r in result["runs"]] == [1, 2, 2, 2, 1]


def test_switching_filter_worked_example_and_no_history():
    f = SwitchingPairFilter(threshold=0.5)
    first = np.array([[0, 0.9], [0.9, 0]])
    assert np.array_equal(f.update(["a", "b"], first, 0.8), first)  # no history: the model's own values
    # memory 0.8: switch probability 0.1; prior 0.9 * 0.9 + 0.1 * 0.1 = 0.82; evidence logit(0.3)
    out = f.update(["a", "b"], np.array([[0, 0.3], [0.3, 0]]), 0.8)
    expected = 1 / (1 + np.exp(-(np.log(0.82 / 0.18) + np.log(0.3 / 0.7))))
    assert out[0, 1] == pytest.approx(expected) and out[1, 0] == pytest.approx(expected) and out[0, 0] == 0.0
    # memory 0 is the single-frame method
    cur = np.array([[0, 0.2], [0.2, 0]])
    assert np.array_equal(f.update(["a", "b"], cur, 0.0), cur)
    # the evidence is read about the model's threshold: at the threshold, only the prior speaks
    g = SwitchingPairFilter(threshold=0.3)
    g.update(["a", "b"], np.array([[0, 0.8], [0.8, 0]]), 0.9)
    assert g.update(["a", "b"], np.array([[0, 0.3], [0.3, 0]]), 0.9)[0, 1] > 0.3
    with pytest.raises(ValueError, match=r"threshold must be in \(0, 1\)"):
        SwitchingPairFilter(threshold=1.0)
    with pytest.raises(ValueError, match="repeat"):
        f.update(["a", "a"], np.zeros((2, 2)), 0.5)


def test_switching_filter_follows_strong_evidence_at_once_where_the_exponential_one_lags():
    together, apart = np.array([[0, 0.99], [0.99, 0]]), np.array([[0, 0.001], [0.001, 0]])
    switching, exponential = SwitchingPairFilter(threshold=0.5), PairFilter()
    for _ in range(20):
        switching.update(["a", "b"], together, 0.9)
        exponential.update(["a", "b"], together, 0.9)
    # the pair splits, and the network is sure of it: the switching filter's prior is capped at
    # logit(1 - 0.05), so one such frame flips the pair; the exponential filter still holds it
    assert switching.update(["a", "b"], apart, 0.9)[0, 1] < 0.5
    assert exponential.update(["a", "b"], apart, 0.9)[0, 1] > 0.5
    # weak evidence against (0.4) leans on the past: the pair stays together
    s2 = SwitchingPairFilter(threshold=0.5)
    for _ in range(5):
        s2.update(["a", "b"], together, 0.9)
    assert s2.update(["a", "b"], np.array([[0, 0.4], [0.4, 0]]), 0.9)[0, 1] > 0.5


def test_growl_like_methods_use_the_switching_filter_and_others_the_exponential_one():
    growl_like = TemporalGrouping(FlickerGROWL())
    assert growl_like.filter_kind == "switching" and isinstance(growl_like.filter, SwitchingPairFilter)
    assert isinstance(TemporalGrouping(FlickerGROWL(), filter_kind="exponential").filter, PairFilter)
    prox = make_method("proximity", distance_m=1.2, tune=False)
    assert TemporalGrouping(prox).filter_kind == "exponential"
    with pytest.raises(ValueError, match="needs link probabilities"):
        TemporalGrouping(prox, filter_kind="switching")
    with pytest.raises(ValueError, match="unknown kind"):
        TemporalGrouping(prox, filter_kind="kalman")


def test_run_temporal_scores_both_filters_for_a_method_with_probabilities():
    from services.grouper.evaluation import run_temporal
    from services.grouper.protocols import Split

    est = FlickerGROWL(odd=("v_2", "t_3"))
    split = Split("s", [], [frame(f"v_{k}") for k in range(6)], [frame(f"t_{k}") for k in range(6)])
    out = run_temporal(est, split)
    assert out["filter"] == "switching" and out["memory"] > 0
    assert out["scores"]["T=2/3"]["f1"] == pytest.approx(1.0)  # the odd test frame is held by the past
    # per-frame scores for the paired bootstrap: the single-frame method misses on the odd frame only
    assert out["stream_lengths"] == [6]
    single, temporal = out["per_frame"]["T=2/3"]["single"], out["per_frame"]["T=2/3"]["temporal"]
    assert [k for k, pr in enumerate(single) if pr != [1.0, 1.0]] == [3] and temporal == [[1.0, 1.0]] * 6
    alt = out["alternatives"]["exponential"]
    assert alt["filter"] == "exponential" and set(alt["validation_f1_by_memory"]) == {
        "0",
        "0.2",
        "0.4",
        "0.5",
        "0.6",
        "0.7",
        "0.8",
        "0.9",
    }
    assert set(out["validation_f1_by_memory"]) == {"0", "0.2", "0.4", "0.6", "0.8", "0.9", "0.96", "0.98"}
