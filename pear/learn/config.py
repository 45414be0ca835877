"""Training configuration: small dataclasses, one per part of the agent, nested in :class:`TrainConfig`.

Every field has a one-line help string (shown by ``pear train --show-config``). A field is named two
ways on the command line: dotted, ``--set imitation.psi=0.05``, and by its flat name, ``--set psi=0.05``,
the name run folders have always used (``config.json`` of older runs is flat and still loads). Where the
values of the presets came from is in docs/learning.md, not here.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator

import math

from pear.errors import UsageError
from pear.learn.algos import ALGOS
from pear.learn.relabel import CHOICES as RELABEL_CHOICES
from pear.learn.sac import SACConfig
from pear.splits import MAX_SEED, SPLIT_SIZE


def _f(default: Any, help: str, flat: str | None = None, *, choices: tuple[str, ...] | None = None,
       ge: float | None = None, gt: float | None = None, le: float | None = None, lt: float | None = None) -> Any:
    """A config field with its help string, where it differs from the field's name its flat name, and the
    values it takes: ``choices`` for a string, bounds (``ge`` >=, ``gt`` >, ``le`` <=, ``lt`` <) for a number
    (each element of a tuple). :meth:`TrainConfig.from_dict` checks them (and that numbers are finite)."""
    meta = {"help": help, **({"flat": flat} if flat else {}), **({"choices": choices} if choices else {}),
            **{k: v for k, v in (("ge", ge), ("gt", gt), ("le", le), ("lt", lt)) if v is not None}}
    if isinstance(default, (list, dict, tuple)):
        return field(default_factory=lambda: default, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass
class StructureConfig:
    """How the agent is built: levels, period, action space of the high level, exploration."""

    levels: int = _f(2, "1 = flat agent, 2 = hierarchical (the high level proposes a subgoal every c steps)", ge=1, le=2)
    c: int = _f(0, "high-level period in env steps; 0 = the environment's c", ge=0, le=10_000)
    primitives: bool = _f(False, "RAPS: one agent step is one parameterised primitive run for at most c env steps; "
                          "needs il=none")
    subgoal_range: float = _f(0.0, "high-level action: 0 = a point of the goal box (paper); r > 0 = an offset of at "
                              "most r (m) per axis from the achieved goal (HIRO's relative subgoals)", ge=0)
    subgoal_space: str = _f("env", "where the high level's subgoals live: env = the env's own subgoal space where it "
                            "has one (the anchored rope: bend angles), else the goal box; box = always the goal box",
                            choices=("env", "box"))
    noop_within: float = _f(0.0, "the low level acts the env's no-op (the rope: a poke off the rope) while within "
                            "this goal distance of its subgoal; 0 = off", ge=0)
    random_eps: float = _f(0.0, "probability of a uniformly random action or subgoal in training episodes", ge=0,
                          le=1)
    miss_penalty: float = _f(0.0, "extra high-level reward subtracted when the low level misses its subgoal "
                            "(hier-neg)", ge=0)
    hindsight_action: bool = _f(False, "HAC: the high level stores the goal reached after c steps as its action")
    subgoal_test: float = _f(0.0, "HAC: probability that a training subgoal is tested (missed: penalty -c, no "
                             "bootstrap); 0 = off", ge=0, le=1)
    high_q_low: str = _f("gamma", "lower bound of the high level's clipped targets: gamma = -1/(1-gamma), c = -c "
                        "(HAC)", choices=("gamma", "c"))
    augment: str = _f("none", "training-row augmentation by the env's symmetries: none, reflect (mirrors), dihedral "
                      "(mirrors and transposes); needs env.reflect", choices=("none", "reflect", "dihedral"))


@dataclass
class ReplayConfig:
    """What each gradient step sees, and how many there are."""

    batch_size: int = _f(256, "rows per gradient step, online and expert together", ge=1, le=1 << 20)
    expert_fraction: float = _f(0.125, "fraction of each batch drawn from the expert rows", ge=0, le=1)
    buffer_size: int = _f(500_000, "online replay capacity in transitions (low level; the high level gets "
                          "buffer_size // c)", ge=1, le=100_000_000)
    her_k: int = _f(4, "HER 'future' relabeling ratio k (relabeled per real goal); 0 = off", ge=0, le=1000)
    updates_per_episode: int = _f(10, "gradient steps per level after each training episode", ge=0)
    low_full_episode: bool = _f(False, "the low level also stores each whole episode and each demo under its final "
                                "goal, HER over the whole episode (the authors' code)")


@dataclass
class ImitationConfig:
    """The imitation term on the actors, or the discriminator that replaces the env's reward (DAC)."""

    term: str = _f("irl", "imitation term at both levels: none, bc (behaviour cloning), irl (GAIL)", flat="il",
                  choices=("none", "bc", "irl"))
    term_high: str = _f("", "the high level's own imitation term; empty = the same as term", flat="il_high",
                       choices=("", "none", "bc", "irl"))
    psi: float = _f(0.005, "weight psi of the imitation term in the actor loss", ge=0)
    psi_high: float = _f(0.0, "psi of the high level alone; 0 = psi (the paper: one psi for both levels)", ge=0)
    bc_only: bool = _f(False, "no RL: the actors learn from the BC term alone (bc, hbc)")
    bc_qfilter: bool = _f(False, "BC only on rows where the critic prefers the expert's action (authors' code)")
    disc_lr: float = _f(1e-3, "discriminator learning rate", gt=0, le=1)
    disc_gp: float = _f(0.0, "weight of a zero-centred gradient penalty on the discriminators; 0 = off", ge=0)
    gan_beta1: float = _f(0.9, "Adam beta1 of the discriminators and of the actors they train (GAN practice: 0.5)",
                         ge=0, lt=1)
    reward_source: str = _f("env", "critic reward: env (sparse, HER-relabeled) or discriminator (DAC)",
                           choices=("env", "discriminator"))


@dataclass
class RelabelConfig:
    """Subgoal supervision from the demos: the dataset D_g and how it is rebuilt (SPEC §4)."""

    mode: str = _f("adaptive", "subgoal supervision: adaptive (the critic's reachability), fixed (every k "
                   "steps), single (each demo one segment, its last state the subgoal), none", flat="relabel",
                   choices=("adaptive", "fixed", "single", "none"))
    window: int = _f(0, "k of mode=fixed in env steps; 0 = c", ge=0)
    q_thresh: float = _f(0.0, "adaptive threshold Q_thresh: on the normalised scale [0, 100] (normalize=true), "
                         "else a raw critic value in [-1/(1-gamma), 0]")
    reach: int = _f(0, "adaptive threshold in steps: a candidate fails when the low-level critic expects more "
                    "than this many steps to reach it (raw Q < -(1-gamma^k)/(1-gamma)); 0 = use q_thresh",
                    flat="relabel_reach", ge=0, le=100_000)
    normalize: bool = _f(True, "normalise each demo's scores to [0, 100] before the threshold (paper)",
                         flat="relabel_normalize")
    choose: str = _f("last_reachable", "subgoal at a failing score: last_reachable (paper) or first_failing "
                     "(authors' code)", flat="relabel_choose", choices=RELABEL_CHOICES)
    action: str = _f("prev", "action scored: prev = pi_L(s_{i-1}, s_i) (paper), init = pi_L(s_init, s_i) "
                     "(authors' code)", flat="relabel_action", choices=("prev", "init"))
    cap: int = _f(0, "most candidates per segment; 0 = c (authors' code), -1 = no cap (paper)",
                  flat="relabel_window", ge=-1, le=100_000)
    repopulate_every: int = _f(2500, "rebuild D_g with the current critic every p env steps; 0 = build once", ge=0)


@dataclass
class MarginConfig:
    """The margin objective on out-of-distribution subgoals (a CQL-like term on a critic)."""

    on: bool = _f(True, "margin objective on or off", flat="margin")
    level: str = _f("low", "critic that gets the term: low (paper) or high (authors' code)", flat="margin_level",
                   choices=("low", "high"))
    weight: float = _f(0.05, "weight of the margin term", flat="margin_weight", ge=0)


@dataclass
class EvalConfig:
    """The evaluation grid: deterministic actor on fixed configurations of the test and train splits."""

    every: int = _f(10_000, "env steps between evaluations (the metrics grid)", flat="eval_every", ge=1)
    episodes: int = _f(50, "test-split configurations per grid evaluation", flat="eval_episodes", ge=1,
                      le=SPLIT_SIZE)
    train_episodes: int = _f(20, "train-split configurations per evaluation", flat="eval_train_episodes", ge=1,
                            le=SPLIT_SIZE)
    final_episodes: int = _f(100, "test-split configurations of the final evaluation", flat="final_eval_episodes",
                            ge=1, le=SPLIT_SIZE)
    final_train_episodes: int = _f(0, "train-split configurations of the final evaluation (100: the authors' "
                                   "protocol); 0: as many as a grid evaluation's", flat="final_eval_train_episodes",
                                   ge=0, le=SPLIT_SIZE)
    fork: bool = _f(True, "grid evaluations in a forked child at nice 19 while training goes on (Linux); same "
                    "metrics", flat="eval_async")
    snapshots: bool = _f(True, "save the policy's weights at every evaluation (snapshots/step_<env_steps>.pt)")


@dataclass
class TrainConfig:
    """One training run: what to train on, for how long, and the settings of each part."""

    algo: str = _f("pear-irl", "algorithm (`pear algos` lists them)", choices=tuple(ALGOS))
    env: str = _f("maze", "environment short name, or module:Class of a custom env with the same contract")
    seed: int = _f(0, "seed of networks, exploration, replay sampling and training configurations", ge=0,
                  le=MAX_SEED)
    preset: str = _f("cpu", "size preset: cpu (minutes on 2 cores) or paper (the paper's sizes)",
                    choices=("cpu", "paper"))
    demos: str = _f("", "HDF5 demo file; its train split is used")
    n_demos: int = _f(100, "use at most this many successful train demos", ge=1)
    demo_tail: int = _f(-1, "keep this many steps of each demo after its first success; -1 = all", ge=-1)
    steps: int = _f(100_000, "total environment steps of training", ge=1)
    train_configs: str = _f("pool", "configurations of the training episodes: pool (the 100 of the train split) or "
                            "fresh (a new draw each episode, outside the valid and test splits)",
                            choices=("pool", "fresh"))
    threads: int = _f(1, "torch intra-op threads of this run", ge=1, le=1024)
    norm_inputs: str = _f("all", "statistics of the input normalisers: all (demo and online inputs) or demos "
                          "(the demos' only, fixed)", choices=("all", "demos"))
    norm_goals: str = _f("given", "goals in the online statistics (norm_inputs=all): given (each episode's) or "
                         "relabelled (also the achieved goals HER relabels with)", choices=("given", "relabelled"))
    structure: StructureConfig = field(default_factory=StructureConfig)
    sac: SACConfig = field(default_factory=SACConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    relabel: RelabelConfig = field(default_factory=RelabelConfig)
    margin: MarginConfig = field(default_factory=MarginConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), indent=2)

    def flat(self) -> dict[str, Any]:
        """Every field by its flat name (the keys of older run folders' config.json and of variant labels)."""
        return {name: value for name, _, value, _ in self.fields()}

    def fields(self) -> Iterator[tuple[str, str, Any, str]]:
        """(flat name, dotted name, value, help) of every field, top-level fields first, then group by group."""
        for f in dataclasses.fields(self):
            if f.name in GROUPS:
                group = getattr(self, f.name)
                for g in dataclasses.fields(group):
                    yield (g.metadata.get("flat", g.name), f"{f.name}.{g.name}", getattr(group, g.name),
                           g.metadata.get("help", ""))
            else:
                yield f.name, f.name, getattr(self, f.name), f.metadata.get("help", "")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "TrainConfig":
        """A config from nested groups (``{"sac": {"lr": ...}}``), dotted or flat names, or any mix of
        them (older run folders are flat); fields not given take their defaults."""
        values = check(coerce(flatten(d)))
        top: dict[str, Any] = {}
        groups: dict[str, dict[str, Any]] = {g: {} for g in GROUPS}
        for name, value in values.items():
            group, attr = FIELDS[name]
            (groups[group] if group else top)[attr] = value
        return check_together(cls(**top, **{g: GROUP_TYPES[g](**kw) for g, kw in groups.items()}))


#: the nested groups of TrainConfig and their classes
GROUP_TYPES: dict[str, type] = {f.name: f.default_factory for f in dataclasses.fields(TrainConfig)  # type: ignore[misc]
                                if f.default_factory is not dataclasses.MISSING}
GROUPS = tuple(GROUP_TYPES)
#: flat name -> (group or "" for a top-level field, attribute name in it)
FIELDS: dict[str, tuple[str, str]] = {}
#: flat name -> its annotation as written ("int", "tuple[int, ...]", "float | None", ...)
TYPES: dict[str, str] = {}
for _f_ in dataclasses.fields(TrainConfig):
    if _f_.name in GROUP_TYPES:
        for _g in dataclasses.fields(GROUP_TYPES[_f_.name]):
            FIELDS[_g.metadata.get("flat", _g.name)] = (_f_.name, _g.name)
            TYPES[_g.metadata.get("flat", _g.name)] = str(_g.type)
    else:
        FIELDS[_f_.name], TYPES[_f_.name] = ("", _f_.name), str(_f_.type)
assert len(FIELDS) == sum(len(dataclasses.fields(t)) for t in (TrainConfig, *GROUP_TYPES.values())) - len(GROUPS), \
    "two config fields share a flat name"
#: dotted name -> flat name
DOTTED: dict[str, str] = {f"{g}.{a}" if g else a: flat for flat, (g, a) in FIELDS.items()}

#: flat name -> the field's metadata (help, choices, bounds)
META: dict[str, Any] = {}
for _f_ in dataclasses.fields(TrainConfig):
    for _g in (dataclasses.fields(GROUP_TYPES[_f_.name]) if _f_.name in GROUP_TYPES else [_f_]):
        META[_g.metadata.get("flat", _g.name)] = _g.metadata
#: the string fields with a fixed set of values (a --set typo is a usage error)
CHOICES: dict[str, tuple[str, ...]] = {k: tuple(m["choices"]) for k, m in META.items() if "choices" in m}
_BOUND_TEXT = {"ge": ">=", "gt": ">", "le": "<=", "lt": "<"}


def spelled(value: Any) -> str:
    """A field's value as ``--set`` takes it (``false``, ``-10``, ``512,512``), so that a run's label or a
    field's range can be typed back as an option."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (tuple, list)):
        return ",".join(map(spelled, value))
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def bounds(name: str) -> str:
    """The range of a numeric field in words (``>= 0 and <= 1``), '' where it has none."""
    return " and ".join(f"{_BOUND_TEXT[k]} {spelled(META[name][k])}" for k in _BOUND_TEXT if k in META[name])


def check(values: dict[str, Any]) -> dict[str, Any]:
    """Values (flat names, already coerced) against their fields' choices and bounds; numbers must be
    finite. UsageError naming the field and what it takes."""
    for key, value in values.items():
        meta = META[key]
        if "choices" in meta and value not in meta["choices"]:
            raise UsageError(f"bad value for {key}: {value!r}; choose one of: {', '.join(map(repr, meta['choices']))}")
        numbers = value if isinstance(value, tuple) else (value,)
        for x in numbers:
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                continue
            if isinstance(x, float) and not math.isfinite(x):
                raise UsageError(f"bad value for {key}: {value!r}; it must be a finite number")
            limits = (("ge", x >= meta.get("ge", -math.inf)), ("gt", x > meta.get("gt", -math.inf)),
                      ("le", x <= meta.get("le", math.inf)), ("lt", x < meta.get("lt", math.inf)))
            if not all(ok for _, ok in limits):
                what = "each width" if isinstance(value, tuple) else "it"
                raise UsageError(f"bad value for {key}: {value!r}; {what} must be {bounds(key)}")
    return values


def check_together(cfg: TrainConfig) -> TrainConfig:
    """The ranges that depend on another field: the adaptive threshold on its own scale. UsageError naming
    both fields."""
    r = cfg.relabel
    if r.mode == "adaptive" and r.reach == 0:
        if r.normalize and not 0 <= r.q_thresh <= 100:
            raise UsageError(f"bad value for q_thresh: {spelled(r.q_thresh)}; with relabel_normalize=true it must be "
                             ">= 0 and <= 100 (the normalised scale)")
        q_min = -1.0 / (1.0 - cfg.sac.gamma)
        if not r.normalize and not q_min - 1e-9 * abs(q_min) <= r.q_thresh <= 0:
            raise UsageError(f"bad value for q_thresh: {spelled(r.q_thresh)}; with relabel_normalize=false it must be "
                             f">= {q_min:.4g} and <= 0 (a raw critic value at gamma {spelled(cfg.sac.gamma)})")
    return cfg


#: the relabel fields that one mode alone reads (flat names)
MODE_FIELDS: dict[str, frozenset[str]] = {
    "adaptive": frozenset({"relabel_reach", "q_thresh", "relabel_normalize", "relabel_choose", "relabel_action",
                           "relabel_window"}),
    "fixed": frozenset({"window"}),
}


def check_applies(cfg: TrainConfig, keys: Iterable[str]) -> TrainConfig:
    """UsageError for a field set by hand (flat names) that the config's relabel mode ignores, so that
    ``--set relabel_reach=20`` on a preset that cuts one segment per demo is not silently a no-op."""
    for key in sorted(keys):
        for mode, fields in MODE_FIELDS.items():
            if key in fields and cfg.relabel.mode != mode:
                raise UsageError(f"{key} applies to relabel={mode} only; this config cuts relabel={cfg.relabel.mode} "
                                 f"(add --set relabel={mode})")
    return cfg


def flatten(d: dict[str, Any]) -> dict[str, Any]:
    """Nested groups and dotted names to flat names; UsageError on a name that is no field."""
    out: dict[str, Any] = {}
    for key, value in d.items():
        if key in GROUP_TYPES and isinstance(value, dict):
            for attr, v in value.items():
                out[_flat_name(f"{key}.{attr}")] = v
        else:
            out[_flat_name(key)] = value
    return out


def _flat_name(key: str) -> str:
    if key in FIELDS:
        return key
    if key in DOTTED:
        return DOTTED[key]
    raise UsageError(f"unknown config key {key!r} (`pear train --show-config` lists them)")


def coerce(values: dict[str, Any]) -> dict[str, Any]:
    """Check and convert values (from --set, JSON or a preset) to the fields' types; keys by flat name."""
    out = {}
    for k, v in values.items():
        t = TYPES[k]
        try:
            if v is None or (isinstance(v, str) and v.lower() == "none" and t.endswith("| None")):
                if not t.endswith("| None"):
                    raise ValueError(v)
                v = None
            elif t.startswith("tuple"):
                v = tuple(int(h) for h in (v if isinstance(v, (list, tuple)) else str(v).split(",")))
            elif t == "bool":
                if isinstance(v, str):
                    if v.lower() not in ("true", "false", "1", "0"):
                        raise ValueError(v)
                    v = v.lower() in ("true", "1")
                v = bool(v)
            elif t == "int":
                if isinstance(v, float) and not v.is_integer():
                    raise ValueError(v)
                v = int(v)
            elif t.startswith("float"):
                v = float(v)
            elif t == "str":
                v = str(v)
        except (TypeError, ValueError, OverflowError) as exc:
            raise UsageError(f"bad value for {k} ({t}): {v!r}") from exc
        out[k] = v
    return out
