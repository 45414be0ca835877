"""Subgoal relabeling of expert demonstrations (the paper's Algorithm 1) and the subgoal dataset D_g.

:func:`adaptive_subgoals` is the selection rule alone, over an abstract ``score(init, candidates)``
(the low-level critic in training, anything in tests); :func:`fixed_window_segments` is the relay /
fixed-window rule of the RPL-style baselines, :func:`single_segment` the whole demo as one segment; :func:`build_subgoal_data` turns chosen subgoal indices
into the high-level rows of D_g and the low-level expert rows that go with them.

Switches of SPEC §4 and where they live:

- subgoal choice: ``choose="last_reachable"`` (paper: s_{i-1}) or ``"first_failing"`` (authors' code: s_i);
- window cap: ``max_window`` (authors' code: c candidates, i.e. c+1 states per segment; paper: none);
- normalisation: ``normalize=True`` maps the scores of one call to [0, 100] by (Q - min) / (max - min) * 100
  (the appendix writes "/max", which for Q <= 0 would make every score <= 0; we read it as the range).
  When all scores of a call are equal (to within ``SPAN_TOL``, relative) there is nothing to rank and every
  candidate counts as reachable.
  With normalised scores, ``q_thresh = 0`` can never fire (the minimum maps to 0, and 0 < 0 is false),
  so the paper's Q_thresh = 0 turns adaptive relabeling into a fixed window of ``max_window`` (or a single
  segment without a cap); ``normalize=False`` compares raw critic values with ``q_thresh`` instead;
- the action in the score (paper: a_i = pi_L(s_{i-1}, s_i); code: pi_L(s_init, s_i)) is chosen by the
  caller that builds ``score`` (see ``pear.learn.agents.HierarchicalAgent.subgoal_scorer``);
- a threshold in steps: :func:`reach_threshold` turns "reachable within k steps" into the raw critic value
  it means under rewards of -1 per step (:func:`reach_steps` reads a critic value back as steps).

Every cut is a :class:`Segments`: the subgoal indices and why each segment ended (the threshold fired, the
window cap was hit, or the demo ended), whose :meth:`Segments.stats` are what training logs per re-population.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from pear.errors import UsageError

Score = Callable[[int, np.ndarray], np.ndarray]
ManyScore = Callable[[list[tuple[int, int, np.ndarray]]], list[np.ndarray]]
CHOICES = ("last_reachable", "first_failing")
#: why a segment ended: the threshold fired, the window cap (or fixed window) was reached, the demo ended
ENDS = ("threshold", "cap", "end")
#: relative score range below which all candidates of a call count as equal (and reachable)
SPAN_TOL = 1e-5


def _check(length: int, choose: str, max_window: int | None) -> None:
    if choose not in CHOICES:
        raise UsageError(f"choose must be one of {CHOICES}, got {choose!r}")
    if max_window is not None and max_window < 1:
        raise UsageError(f"max_window must be >= 1 or None, got {max_window}")
    if length < 2:
        raise UsageError(f"a demo needs at least 2 states to relabel, got {length}")


def _choose(values: list[np.ndarray], counts: np.ndarray, q_thresh: float, normalize: bool,
            choose: str) -> tuple[np.ndarray, np.ndarray]:
    """The rule of Algorithm 1 for one round of open segments at once: the offset of each segment's
    subgoal among its candidates, and whether the threshold fired. ``values[r]`` are the ``counts[r]`` scores of segment r; padded to one
    (rows, max count) array so normalising, thresholding and choosing are a few numpy calls per round."""
    for v, n in zip(values, counts):
        if np.shape(v)[0] != n:
            raise UsageError(f"score returned {np.shape(v)[0]} values for {n} candidates")
    rows = len(counts)
    width = int(counts.max())
    valid = np.arange(width)[None, :] < counts[:, None]
    v = np.zeros((rows, width))
    v[valid] = np.concatenate([np.asarray(x, dtype=np.float64).reshape(-1) for x in values])
    if normalize:
        lo = np.where(valid, v, np.inf).min(1, keepdims=True)
        hi = np.where(valid, v, -np.inf).max(1, keepdims=True)
        span = hi - lo
        # spans at float-rounding level (e.g. identical idle states at a demo's end) carry no ranking
        flat = span <= SPAN_TOL * (1.0 + np.where(valid, np.abs(v), 0.0).max(1, keepdims=True))
        v = np.where(flat, 100.0, (v - lo) / np.where(flat, 1.0, span) * 100.0)
    failing = (v < q_thresh) & valid
    first = failing.argmax(1)
    late = first - 1 if choose == "last_reachable" else first
    fired = failing.any(1)
    return np.where(~fired, counts - 1, np.where(first == 0, 0, late)), fired


def reach_threshold(steps: float, gamma: float) -> float:
    """The raw critic value of a subgoal ``steps`` steps away under rewards of -1 per step and discount
    ``gamma``: -(1 - gamma^k) / (1 - gamma). A candidate scored below it is expected to take longer."""
    return -(1.0 - gamma ** steps) / (1.0 - gamma)


def reach_steps(q: np.ndarray, gamma: float) -> np.ndarray:
    """The inverse of :func:`reach_threshold`: the steps a critic value q means under -1 per step and
    discount ``gamma`` (very large where q is at or below the floor -1/(1-gamma))."""
    inside = np.clip(1.0 + (1.0 - gamma) * np.asarray(q, np.float64), 1e-12, None)
    return np.log(inside) / np.log(gamma)


@dataclass
class Segments:
    """Where relabeling cut each demo: subgoal indices (increasing, ending at the demo's last state) and,
    per segment, why it ended (one of :data:`ENDS`)."""

    subgoals: list[list[int]]
    ends: list[list[str]]

    def __add__(self, other: "Segments") -> "Segments":
        return Segments(self.subgoals + other.subgoals, self.ends + other.ends)

    def stats(self) -> dict[str, float]:
        """What a re-population did: subgoals per demo (mean, min, max), mean segment length in steps and
        the share of segments that each reason ended."""
        counts = np.array([len(s) for s in self.subgoals])
        lengths = np.concatenate([np.diff([0, *s]) for s in self.subgoals])
        ends = [e for demo in self.ends for e in demo]
        return {"demos": len(self.subgoals), "subgoals_mean": round(float(counts.mean()), 4),
                "subgoals_min": int(counts.min()), "subgoals_max": int(counts.max()),
                "segment_mean": round(float(lengths.mean()), 4),
                **{f"ended_{e}": round(ends.count(e) / len(ends), 4) for e in ENDS}}


def adaptive_subgoals(score: Score, length: int, q_thresh: float, *, normalize: bool = True,
                      choose: str = "last_reachable", max_window: int | None = None) -> list[int]:
    """Subgoal indices (increasing, ending with ``length - 1``) for a demo of ``length`` states.

    From ``init = 0``: candidates ``init+1 .. length-1`` (at most ``max_window``) are scored in one call;
    the first whose (optionally normalised) score is below ``q_thresh`` ends the segment; the subgoal
    is the candidate before it (``"last_reachable"``) or that candidate (``"first_failing"``); if the
    first candidate already fails the subgoal is ``init+1``; if none fails, the last candidate.
    """
    many = lambda requests: [score(init, c) for _, init, c in requests]
    return adaptive_subgoals_many(many, [length], q_thresh, normalize=normalize, choose=choose,
                                  max_window=max_window).subgoals[0]


def adaptive_subgoals_many(score_many: ManyScore, lengths: Sequence[int], q_thresh: float, *, normalize: bool = True,
                           choose: str = "last_reachable", max_window: int | None = None) -> Segments:
    """:func:`adaptive_subgoals` for many demos in lockstep: each round asks ``score_many`` for the open
    segment of every unfinished demo at once, as ``[(demo, init, candidates), ...]`` -> list of scores, so
    a whole re-population costs one batched critic call per round instead of one per (demo, segment)."""
    for n in lengths:
        _check(n, choose, max_window)
    lengths_ = np.asarray(lengths, dtype=np.int64)
    init = np.zeros(len(lengths_), dtype=np.int64)
    out = Segments([[] for _ in lengths_], [[] for _ in lengths_])
    open_ = np.flatnonzero(init < lengths_ - 1)
    while open_.size:
        stop = lengths_[open_] if max_window is None else np.minimum(lengths_[open_], init[open_] + 1 + max_window)
        requests = [(int(d), int(i), np.arange(i + 1, e)) for d, i, e in zip(open_, init[open_], stop)]
        offset, fired = _choose(score_many(requests), stop - init[open_] - 1, q_thresh, normalize, choose)
        capped = stop < lengths_[open_]
        init[open_] += 1 + offset
        for d, f, cap in zip(open_, fired, capped):
            out.subgoals[d].append(int(init[d]))
            out.ends[d].append("threshold" if f else "cap" if cap else "end")
        open_ = open_[init[open_] < lengths_[open_] - 1]
    return out


def fixed_window_segments(length: int, k: int) -> Segments:
    """Every k-th state as a subgoal: ``k, 2k, ...`` ending with ``length - 1`` (relay relabeling); each
    segment but the last ends at the window, which counts as the cap."""
    if k < 1:
        raise UsageError(f"window k must be >= 1, got {k}")
    if length < 2:
        raise UsageError(f"a demo needs at least 2 states to relabel, got {length}")
    subs = list(range(k, length - 1, k)) + [length - 1]
    return Segments([subs], [["cap"] * (len(subs) - 1) + ["end"]])


def single_segment(length: int) -> Segments:
    """The whole demo as one segment: its last state is the only subgoal."""
    if length < 2:
        raise UsageError(f"a demo needs at least 2 states to relabel, got {length}")
    return Segments([[length - 1]], [["end"]])


@dataclass
class DemoArrays:
    """One demo as state sequences: obs/ag (N+1, .), actions (N, A), desired goal (N+1, .)."""

    obs: np.ndarray
    ag: np.ndarray
    goal: np.ndarray
    actions: np.ndarray

    @classmethod
    def from_episode(cls, ep) -> "DemoArrays":
        """From a ``pear.data.hdf5.Episode``: states s_0..s_N are obs[0..N-1] plus next_obs[N-1]."""
        seq = {k: np.concatenate([ep.obs[k], ep.next_obs[k][-1:]]) for k in ("observation", "achieved_goal",
                                                                              "desired_goal")}
        return cls(seq["observation"], seq["achieved_goal"], seq["desired_goal"], np.asarray(ep.actions))

    def head(self, n: int) -> "DemoArrays":
        """The first n transitions (all if shorter)."""
        return DemoArrays(self.obs[:n + 1], self.ag[:n + 1], self.goal[:n + 1], self.actions[:n])

    def __len__(self) -> int:
        return len(self.obs)


@dataclass
class SubgoalData:
    """D_g: high-level rows (state, final goal, expert subgoal, next state) and low-level expert rows."""

    hl: dict[str, np.ndarray]
    ll: dict[str, np.ndarray]
    subgoals: list[np.ndarray] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.hl["obs"])


def build_subgoal_data(demos: Sequence[DemoArrays], subgoals: Sequence[Sequence[int]],
                       reward_fn: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> SubgoalData:
    """Rows of D_g from chosen subgoal indices, vectorised per demo.

    For a segment init -> sub, every state s_j (init <= j < sub) gives a high-level row
    (s_j, g, ag(s_sub), next state s_sub, reward r(ag(s_sub), g); also ag(s_j), which relative subgoals are
    offsets from) and a low-level expert row
    (s_j, ag(s_sub), a_j, s_{j+1}, reward r(ag(s_{j+1}), ag(s_sub))).
    """
    hl: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "ag", "goal", "subgoal", "next_obs", "next_ag", "r",
                                                     "seg")}
    ll: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "goal", "act", "next_obs", "r")}
    kept = []
    for d, subs in zip(demos, subgoals):
        subs = np.asarray(subs, dtype=np.int64)
        n = len(d) - 1
        # for every state j < N, the index of the subgoal of its segment: the first subgoal > j
        sub_of = subs[np.searchsorted(subs, np.arange(n), side="right")]
        sub_ag = d.ag[sub_of]
        hl["obs"].append(d.obs[:n]); hl["ag"].append(d.ag[:n]); hl["goal"].append(d.goal[:n])
        hl["subgoal"].append(sub_ag)
        hl["next_obs"].append(d.obs[sub_of]); hl["next_ag"].append(d.ag[sub_of])
        hl["r"].append(reward_fn(d.ag[sub_of], d.goal[:n])); hl["seg"].append(sub_of)
        ll["obs"].append(d.obs[:n]); ll["goal"].append(sub_ag); ll["act"].append(d.actions)
        ll["next_obs"].append(d.obs[1:]); ll["r"].append(reward_fn(d.ag[1:], sub_ag))
        kept.append(subs)
    cat = lambda parts: {k: np.concatenate(v).astype(np.float32 if k != "seg" else np.int64) for k, v in parts.items()}
    return SubgoalData(cat(hl), cat(ll), kept)


class ScoreRecorder:
    """Wraps a ``score_many`` to keep every request's (init, candidates, values) per demo, for the D_g dump."""

    def __init__(self) -> None:
        self.calls: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {}

    def __call__(self, score_many: ManyScore) -> ManyScore:
        def recorded(requests: list[tuple[int, int, np.ndarray]]) -> list[np.ndarray]:
            values = score_many(requests)
            for (d, init, cand), v in zip(requests, values):
                self.calls.setdefault(d, []).append((init, np.array(cand), np.array(v)))
            return values
        return recorded


def write_subgoal_file(path, dg: SubgoalData, demo_lengths: Sequence[int], recorder: ScoreRecorder | None,
                       attrs: dict) -> None:
    """D_g as HDF5 (SPEC §3): per demo the subgoal indices, its (state, subgoal, next state, goal) rows and
    the critic values each segment was chosen from. Writes ``path`` as given: callers write a temporary
    that they rename into place (pear.outputs.atomic_output). The file is built in memory and written in one
    go: a full disk is then one OSError from the write, not an HDF5 failure inside h5py's object cleanup."""
    import io
    import json

    import h5py

    offsets = np.concatenate([[0], np.cumsum([n - 1 for n in demo_lengths])])
    image = io.BytesIO()
    with h5py.File(image, "w") as f:
        f.attrs["pear_dg_format_version"] = 1
        f.attrs["relabel"] = json.dumps(attrs)
        for i, subs in enumerate(dg.subgoals):
            g = f.create_group(f"demo_{i}")
            g.create_dataset("subgoal_indices", data=np.asarray(subs, np.int64))
            rows = slice(int(offsets[i]), int(offsets[i + 1]))
            for key in ("obs", "goal", "subgoal", "next_obs", "r", "seg"):
                g.create_dataset({"obs": "states", "goal": "final_goals", "subgoal": "subgoals", "next_obs":
                                  "next_states", "r": "rewards", "seg": "subgoal_index"}[key], data=dg.hl[key][rows])
            calls = recorder.calls.get(i, []) if recorder else []
            if calls:
                g.create_dataset("score_init", data=np.array([c[0] for c in calls], np.int64))
                g.create_dataset("score_offsets", data=np.cumsum([0] + [len(c[1]) for c in calls]).astype(np.int64))
                g.create_dataset("score_candidates", data=np.concatenate([c[1] for c in calls]).astype(np.int64))
                g.create_dataset("score_q", data=np.concatenate([c[2] for c in calls]).astype(np.float32))
        f.attrs["num_demos"] = len(dg.subgoals)
        f.attrs["num_rows"] = len(dg)
    with open(path, "wb") as out:
        out.write(image.getbuffer())
