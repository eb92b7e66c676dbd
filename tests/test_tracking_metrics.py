"""The tracking scores on worked examples small enough to count by hand."""

import pytest

from benchmarks.tracking_metrics import (
    TrackedFrame,
    group_scores,
    match_people,
    partition_changes,
    person_scores,
    visible_run_ceiling,
)


def _frame(t, truth, people, truth_groups=(), keys=(), groups=None):
    return TrackedFrame(t, truth, truth_groups, keys, people, groups or {})


def test_people_are_matched_one_to_one_within_half_a_metre():
    truth = {"a": (0.0, 0.0), "b": (1.0, 0.0)}
    assert match_people(truth, {"x": (0.1, 0.0), "y": (0.6, 0.0)}) == {"x": "a", "y": "b"}
    assert match_people(truth, {"x": (0.0, 0.7)}) == {}  # 0.7 m away: no match
    assert match_people(truth, {}) == {}


def test_person_scores_worked_example():
    # actor a: id 1 in all four frames. actor b: id 2, then 3, 3, then missed.
    # IDF1: best one-to-one ids a<->1 (4 frames), b<->3 (2 frames): IDTP 6, 8 true and 7 published
    # detections -> 2*6 / (8+7) = 0.8. One switch (b: 2 -> 3). MOTA = 1 - (1 miss + 0 fp + 1 switch)/8.
    a, b = (0.0, 0.0), (2.0, 0.0)
    near = (2.1, 0.0)
    frames = [
        _frame(0.0, {"a": a, "b": b}, {"1": a, "2": near}),
        _frame(0.1, {"a": a, "b": b}, {"1": a, "3": near}),
        _frame(0.2, {"a": a, "b": b}, {"1": a, "3": near}),
        _frame(0.3, {"a": a, "b": b}, {"1": a}),
    ]
    s = person_scores(frames)
    assert s.idf1 == pytest.approx(0.8) and s.id_switches == 1 and s.mota == pytest.approx(0.75)
    # kept ids: a keeps "1" in 4/4, b keeps "3" in 2/4 frames -> 6/8
    assert s.kept_id_fraction == pytest.approx(6 / 8) and s.actors == 2 and s.actor_frames == 8


def test_a_false_person_lowers_mota_but_not_the_kept_fraction():
    a = (0.0, 0.0)
    frames = [_frame(t, {"a": a}, {"1": a, "ghost": (3.0, 3.0)}) for t in (0.0, 0.1)]
    s = person_scores(frames)
    assert s.mota == pytest.approx(0.0) and s.kept_id_fraction == 1.0  # 1 - 2 fp / 2 objects


def test_partition_changes_count_frames_whose_groups_differ():
    seq = [[["a", "b"]], [["b", "a"]], [["a", "b"], ["c"]], [["a", "b", "c"]], [], []]
    # frame 1 = frame 0 (order), frame 2 = frame 1 (singletons ignored), 3 differs, 4 differs, 5 same
    assert partition_changes(seq) == 2


def test_group_scores_worked_example():
    pos = {"a": (0.0, 0.0), "b": (1.0, 0.0), "c": (0.0, 1.0), "d": (5.0, 5.0), "e": (6.0, 5.0)}
    same = {k.upper(): v for k, v in pos.items()}  # published ids A..E at the actors' positions
    abc = ["a", "b", "c"]
    frames = [
        # t=0: true group g1 (a, b, c) published as "x"; a false group "z" of D and E
        _frame(0.0, pos, same, [abc], ["g1"], {"x": ["A", "B", "C"], "z": ["D", "E"]}),
        # t=1: still "x" but only A and B: 2/3 overlap, matched
        _frame(1.0, pos, same, [abc], ["g1"], {"x": ["A", "B"]}),
        # t=2: g1 now published as "y" (one switch); g2 (d, e) forms, not yet published
        _frame(2.0, pos, same, [abc, ["d", "e"]], ["g1", "g2"], {"y": ["A", "B", "C"]}),
        # t=3: g2 published as "w", 1 s after it formed; "y" covers only A of a, b, c: no match
        _frame(3.0, pos, same, [abc, ["d", "e"]], ["g1", "g2"], {"y": ["A", "D"], "w": ["D", "E"]}),
    ]
    s = group_scores(frames)
    assert s.switches_per_true_group == [1, 0] and s.true_groups == 2 and s.median_switches == 0.5
    assert s.formation_delays_s == [1.0] and s.formed_never_published == 0
    assert s.false_births == 1 and s.published_ids == 4  # z never matched; x, y, w did
    assert s.minutes == pytest.approx(4.0 / 60.0) and s.false_births_per_min == pytest.approx(15.0)
    # published partitions: {xyz}, {x}, {y}, {y, w} -> 3 changes; truth: {g1}, {g1}, {g1, g2}, same -> 1
    assert s.partition_changes == 3 and s.truth_partition_changes == 1


def test_group_matching_is_one_to_one():
    pos = {"a": (0.0, 0.0), "b": (1.0, 0.0)}
    same = {k.upper(): v for k, v in pos.items()}
    frame = _frame(0.0, pos, same, [["a", "b"]], ["g"], {"x": ["A", "B"], "y": ["B", "A"]})
    assert group_scores([frame]).false_births == 1  # only one of the two copies matches g


def test_frames_must_key_every_true_group():
    with pytest.raises(ValueError, match="2 true groups but 1 keys"):
        TrackedFrame(0.0, {}, [["a", "b"], ["c", "d"]], ["g"], {})
    with pytest.raises(ValueError, match="no frames"):
        group_scores([])


def test_the_kept_id_ceiling_splits_an_actor_where_it_is_out_of_view_too_long():
    here = {"a": (0.0, 0.0), "b": (1.0, 0.0)}
    only_b = {"b": (1.0, 0.0)}
    # a: seen at 0.0, 0.1, then out of view until 2.0 (a 1.9 s gap > 1.5 s), seen 2.0 and 2.1 again
    frames = [_frame(t, here if t in (0.0, 0.1, 2.0, 2.1) else only_b, {}) for t in (0.0, 0.1, 1.0, 2.0, 2.1)]
    # b: 5 frames, gaps <= 1.0 s -> one piece of 5; a: pieces of 2 and 2 -> best 2; (5 + 2) / (5 + 4)
    assert visible_run_ceiling(frames, 1.5) == pytest.approx(7 / 9)
    assert visible_run_ceiling(frames, 2.0) == 1.0
