"""Adaptive relabeling (Algorithm 1) against hand-worked cases, the lockstep driver, and D_g rows."""

from __future__ import annotations

import numpy as np
import pytest

from pear.errors import UsageError
from pear.learn.relabel import (DemoArrays, ScoreRecorder, Segments, adaptive_subgoals, adaptive_subgoals_many,
                                build_subgoal_data, fixed_window_segments, reach_threshold, single_segment)


def by_distance(init: int, cand: np.ndarray) -> np.ndarray:
    """A critic that thinks a subgoal is as hard as its distance in steps: Q = -(i - init)."""
    return -(cand - init).astype(float)


def test_raw_threshold_last_reachable_and_first_failing():
    # candidates within 3 steps pass (Q >= -3.5); the first failing one is 4 steps ahead
    assert adaptive_subgoals(by_distance, 10, -3.5, normalize=False) == [3, 6, 9]
    assert adaptive_subgoals(by_distance, 10, -3.5, normalize=False, choose="first_failing") == [4, 8, 9]


def test_first_candidate_failing_still_makes_progress():
    assert adaptive_subgoals(by_distance, 6, 0.5, normalize=False) == [1, 2, 3, 4, 5]
    assert adaptive_subgoals(by_distance, 6, 0.5, normalize=False, choose="first_failing") == [1, 2, 3, 4, 5]


def test_none_failing_takes_last_candidate_and_max_window_caps():
    assert adaptive_subgoals(by_distance, 10, -100.0, normalize=False) == [9]
    assert adaptive_subgoals(by_distance, 10, -100.0, normalize=False, max_window=3) == [3, 6, 9]
    assert adaptive_subgoals(by_distance, 10, -100.0, normalize=False, max_window=4) == [4, 8, 9]
    # the window also bounds what is scored
    seen = []
    adaptive_subgoals(lambda i, c: seen.append(len(c)) or by_distance(i, c), 10, -100.0, normalize=False, max_window=4)
    assert max(seen) == 4


def test_normalised_scores_hand_worked():
    # init 0: Q -1..-9 -> (Q+9)/8*100: 100 .. 0; first below 50 is i=6 (37.5) -> subgoal 5
    # init 5: Q -1..-4 -> 100, 66.7, 33.3, 0 -> fails at i=8 -> 7; init 7: 100, 0 -> 8; init 8: one candidate -> 9
    assert adaptive_subgoals(by_distance, 10, 50.0) == [5, 7, 8, 9]
    # first_failing: init 0 -> 6; init 6: Q -1, -2, -3 -> 100, 50, 0: 50 is not below 50, so 9 fails -> 9
    assert adaptive_subgoals(by_distance, 10, 50.0, choose="first_failing") == [6, 9]


def test_normalised_zero_threshold_never_fires():
    """The paper's Q_thresh = 0 on normalised scores: a single segment, or a fixed window with a cap."""
    assert adaptive_subgoals(by_distance, 12, 0.0) == [11]
    assert adaptive_subgoals(by_distance, 12, 0.0, max_window=5) == [5, 10, 11]


def test_constant_scores_count_as_reachable():
    assert adaptive_subgoals(lambda i, c: np.zeros(len(c)), 7, 10.0) == [6]


def test_two_state_demo():
    assert adaptive_subgoals(by_distance, 2, 10.0) == [1]
    assert fixed_window_segments(2, 5).subgoals == [[1]]


@pytest.mark.parametrize("kwargs", [{"choose": "middle"}, {"max_window": 0}])
def test_bad_options(kwargs):
    with pytest.raises(UsageError):
        adaptive_subgoals(by_distance, 10, 0.0, **kwargs)


def test_bad_length_and_bad_score():
    with pytest.raises(UsageError):
        adaptive_subgoals(by_distance, 1, 0.0)
    with pytest.raises(UsageError):
        adaptive_subgoals(lambda i, c: np.zeros(len(c) + 1), 5, 0.0)


def test_fixed_window_and_single_segment():
    assert fixed_window_segments(10, 3) == Segments([[3, 6, 9]], [["cap", "cap", "end"]])
    assert fixed_window_segments(10, 4) == Segments([[4, 8, 9]], [["cap", "cap", "end"]])
    assert fixed_window_segments(10, 20) == Segments([[9]], [["end"]])
    assert single_segment(10) == Segments([[9]], [["end"]])
    for bad in (lambda: fixed_window_segments(10, 0), lambda: single_segment(1)):
        with pytest.raises(UsageError):
            bad()


def test_why_each_segment_ended_and_the_statistics_hand_counted():
    """Two demos by the distance critic, raw threshold -3.5 (3 steps pass), cap 5:
    demo of 10 states: 0 -> 3 (threshold at 4), 3 -> 6 (threshold), 6 -> 9 (candidates 7, 8, 9 all pass: end);
    demo of 14 states, cap 2: 0 -> 2 (cap), 2 -> 4, ... 10 -> 12 (cap), 12 -> 13 (end)."""
    many = lambda reqs: [by_distance(i, c) for _, i, c in reqs]
    a = adaptive_subgoals_many(many, [10], -3.5, normalize=False, max_window=5)
    assert a == Segments([[3, 6, 9]], [["threshold", "threshold", "end"]])
    b = adaptive_subgoals_many(many, [14], -3.5, normalize=False, max_window=2)
    assert b == Segments([[2, 4, 6, 8, 10, 12, 13]], [["cap"] * 6 + ["end"]])
    both = adaptive_subgoals_many(many, [10, 14], -3.5, normalize=False, max_window=None)
    assert both.subgoals == [[3, 6, 9], [3, 6, 9, 12, 13]]
    assert both.ends == [["threshold", "threshold", "end"], ["threshold"] * 4 + ["end"]]
    # statistics over a + b: subgoals 3 and 7 per demo; segments 3,3,3 and 2,2,2,2,2,2,1 (10 segments, 22 steps)
    st = (a + b).stats()
    assert st == {"demos": 2, "subgoals_mean": 5.0, "subgoals_min": 3, "subgoals_max": 7, "segment_mean": 2.2,
                  "ended_threshold": 0.2, "ended_cap": 0.6, "ended_end": 0.2}


def test_reach_threshold_in_steps():
    """k steps of -1 rewards discounted by gamma: -(1 - gamma^k) / (1 - gamma)."""
    assert reach_threshold(1, 0.98) == pytest.approx(-1.0)
    assert reach_threshold(3, 0.5) == pytest.approx(-(1 + 0.5 + 0.25))
    assert reach_threshold(15, 0.98) == pytest.approx(-13.07, abs=0.01)  # the maze's raw -13 is about 15 steps


@pytest.mark.parametrize("normalize,thresh,window", [(True, 40.0, None), (False, -0.6, 6), (True, 0.0, 4)])
def test_lockstep_driver_matches_per_demo(normalize, thresh, window):
    rng = np.random.default_rng(0)
    lengths = [int(n) for n in rng.integers(2, 40, size=12)]
    tables = [rng.standard_normal((n, n)) for n in lengths]  # score of candidate j from init i

    def one(d):
        return lambda init, cand: tables[d][init, cand]

    def many(requests):
        many.calls += 1
        return [tables[d][init, c] for d, init, c in requests]
    many.calls = 0
    kw = dict(normalize=normalize, max_window=window)
    expect = [adaptive_subgoals(one(d), n, thresh, **kw) for d, n in enumerate(lengths)]
    got = adaptive_subgoals_many(many, lengths, thresh, **kw).subgoals
    assert got == expect
    assert many.calls == max(len(s) for s in expect)  # one batched call per round
    for subs, n in zip(got, lengths):
        assert subs == sorted(set(subs)) and subs[-1] == n - 1


def test_recorder_keeps_every_request():
    rec = ScoreRecorder()
    many = rec(lambda reqs: [by_distance(i, c) for _, i, c in reqs])
    subs = adaptive_subgoals_many(many, [10, 5], -3.5, normalize=False).subgoals
    assert subs == [[3, 6, 9], [3, 4]]
    assert [c[0] for c in rec.calls[0]] == [0, 3, 6]
    np.testing.assert_array_equal(rec.calls[1][0][2], [-1, -2, -3, -4])


def test_subgoal_rows():
    n = 6
    d = DemoArrays(obs=np.arange(n + 1, dtype=float)[:, None], ag=10 + np.arange(n + 1, dtype=float)[:, None],
                   goal=np.full((n + 1, 1), 16.0), actions=np.arange(n, dtype=float)[:, None])
    reward = lambda ag, g: -(np.abs(ag - g)[:, 0] > 0.5).astype(float)
    dg = build_subgoal_data([d], [[2, 5, 6]], reward)
    np.testing.assert_array_equal(dg.hl["seg"], [2, 2, 5, 5, 5, 6])
    np.testing.assert_array_equal(dg.hl["subgoal"][:, 0], [12, 12, 15, 15, 15, 16])
    np.testing.assert_array_equal(dg.hl["next_obs"][:, 0], [2, 2, 5, 5, 5, 6])
    np.testing.assert_array_equal(dg.hl["r"], [-1, -1, -1, -1, -1, 0])
    # low-level expert rows: (s_j, subgoal of j's segment, a_j, s_{j+1}), reward against the subgoal
    np.testing.assert_array_equal(dg.ll["goal"][:, 0], [12, 12, 15, 15, 15, 16])
    np.testing.assert_array_equal(dg.ll["r"], [-1, 0, -1, -1, 0, 0])
    np.testing.assert_array_equal(dg.ll["act"][:, 0], np.arange(n))


def test_demo_tail_cuts_after_first_success():
    from types import SimpleNamespace

    from pear.learn.agents import demo_arrays
    n = 8
    obs = {k: np.arange(n, dtype=float)[:, None] for k in ("observation", "achieved_goal", "desired_goal")}
    nxt = {k: v + 1 for k, v in obs.items()}
    ok = SimpleNamespace(obs=obs, next_obs=nxt, actions=np.arange(n, dtype=float)[:, None], success=True,
                         successes=np.array([0, 0, 1, 0, 1, 1, 1, 1], np.uint8))
    failed = SimpleNamespace(**{**vars(ok), "success": False})
    whole, = demo_arrays([failed, ok], 10)
    assert len(whole) == n + 1
    cut, = demo_arrays([ok, failed], 10, tail=2)  # first success after transition 2: keep 3 + 2 transitions
    np.testing.assert_array_equal(cut.actions[:, 0], [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(cut.obs[:, 0], np.arange(6))
    assert len(demo_arrays([ok], 10, tail=100)[0]) == n + 1
