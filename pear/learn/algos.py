"""The algorithms: each a few field values (flat names) over the shared parts, never code of its own.

Plain data without torch, so the CLI can list the algorithms in its help without loading the learning core.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pear.envs import family


@dataclass(frozen=True)
class Algo:
    """An algorithm: what it is in one line, its field values, and the envs it cannot run on."""

    summary: str
    values: dict[str, Any]
    not_on: tuple[str, ...] = ()
    why_not: str = ""


_OFF = {"margin": False}
#: every algorithm of the paper (SPEC §5); each entry must train end to end (tests/test_train.py)
ALGOS: dict[str, Algo] = {
    "pear-irl": Algo("PEAR: adaptive relabeling re-populated every p steps (the cpu preset: one segment per demo), "
                     "GAIL at both levels, margin term",
                     {"levels": 2, "il": "irl", "relabel": "adaptive", "margin": True}),
    "pear-bc": Algo("PEAR with behaviour cloning at both levels instead of GAIL",
                    {"levels": 2, "il": "bc", "relabel": "adaptive", "margin": True}),
    "pear-irl-no-margin": Algo("PEAR-IRL without the margin term (ablation)",
                               {"levels": 2, "il": "irl", "relabel": "adaptive", **_OFF}),
    "pear-bc-no-margin": Algo("PEAR-BC without the margin term (ablation)",
                              {"levels": 2, "il": "bc", "relabel": "adaptive", **_OFF}),
    "pear-rpl": Algo("PEAR-IRL with RPL's fixed-window subgoals built once (ablation)",
                     {"levels": 2, "il": "irl", "relabel": "fixed", "repopulate_every": 0, **_OFF}),
    "rpl": Algo("Relay Policy Learning (Gupta et al. 2019): fixed-window subgoals built once, BC, SAC",
                {"levels": 2, "il": "bc", "relabel": "fixed", "repopulate_every": 0, **_OFF}),
    "hier": Algo("two SAC levels, no demos",
                 {"levels": 2, "il": "none", "relabel": "none", **_OFF}),
    "hier-neg": Algo("hier plus a -1 high-level reward when the low level misses its subgoal",
                     {"levels": 2, "il": "none", "relabel": "none", **_OFF, "miss_penalty": 1.0}),
    # SAC instead of HAC's DDPG; HER gives the hindsight goals
    "hac": Algo("Hierarchical Actor-Critic (Levy et al. 2019): hindsight actions, subgoal tests, Q in [-c, 0]",
                {"levels": 2, "il": "none", "relabel": "none", **_OFF, "hindsight_action": True,
                 "subgoal_test": 0.2, "high_q_low": "c"}),
    "hac-demos": Algo("HAC plus fixed-window subgoals and BC at both levels (the paper's HAC ablation)",
                      {"levels": 2, "il": "bc", "relabel": "fixed", "repopulate_every": 0, **_OFF,
                       "hindsight_action": True, "subgoal_test": 0.2, "high_q_low": "c"}),
    "hbc": Algo("hierarchical behaviour cloning: fixed-window subgoals, BC at both levels, no RL",
                {"levels": 2, "il": "bc", "relabel": "fixed", "repopulate_every": 0, **_OFF, "bc_only": True}),
    "flat": Algo("one SAC level with HER, no demos",
                 {"levels": 1, "il": "none", "relabel": "none", **_OFF}),
    "her-bc": Algo("flat SAC + HER with Q-filtered BC (Nair et al. 2018)",
                   {"levels": 1, "il": "bc", "bc_qfilter": True, "relabel": "none", **_OFF}),
    "bc": Algo("flat behaviour cloning of the demos, no RL",
               {"levels": 1, "il": "bc", "relabel": "none", **_OFF, "bc_only": True}),
    # half expert rows: DAC's equal expert and policy discriminator batches; episodes end by truncation, which
    # bootstraps, so DAC's absorbing states do not arise
    "dac": Algo("Discriminator-Actor-Critic (Kostrikov et al. 2018): flat SAC on a discriminator's reward",
                {"levels": 1, "il": "irl", "relabel": "none", **_OFF, "reward_source": "discriminator",
                 "her_k": 0, "expert_fraction": 0.5, "disc_gp": 0.01}),
    "raps": Algo("RAPS (Dalal et al. 2021): flat SAC + HER over parameterised primitives (envs/primitives.py)",
                 {"levels": 1, "il": "none", "relabel": "none", **_OFF, "primitives": True},
                 not_on=("rope",), why_not="the rope has no primitives (a poke is already one)"),
}


@dataclass(frozen=True)
class AlgoInfo:
    name: str
    summary: str
    envs: list[str] = field(default_factory=list)


def algo_table(envs: list[str]) -> list[AlgoInfo]:
    """Each algorithm with its summary and the envs of ``envs`` it runs on (`pear algos`, the CLI's help)."""
    return [AlgoInfo(name, a.summary, [e for e in envs if family(e) not in a.not_on]) for name, a in ALGOS.items()]
