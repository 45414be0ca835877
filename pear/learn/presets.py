"""Presets: the sizes and per-environment values over an algorithm's (:mod:`pear.learn.algos`).
:func:`resolve` combines them into a :class:`~pear.learn.config.TrainConfig`.

Values are written with the fields' flat names (``il``, ``psi``, ``relabel_window``: `pear train
--show-config` shows each with its dotted name). Why the cpu preset's values are what they are, with the
runs that chose them, is in docs/learning.md ("Presets").
"""

from __future__ import annotations

from typing import Any

import torch

from pear.envs import family
from pear.errors import UsageError
from pear.learn.algos import ALGOS
from pear.learn.config import TrainConfig, check_applies, coerce, flatten
from pear.learn.device import bf16_native


#: the paper's per-task values (SPEC §4): env steps, psi, p, Q_thresh (every version of a task takes them)
PAPER_ENV: dict[str, dict[str, Any]] = {
    "maze": {"steps": 473_000, "psi": 0.001, "repopulate_every": 11_000, "q_thresh": 10.0},
    "pick": {"steps": 110_000, "psi": 0.005, "repopulate_every": 2_500, "q_thresh": 0.0},
    "bin": {"steps": 132_000, "psi": 0.005, "repopulate_every": 2_500, "q_thresh": 0.0},
    "hollow": {"steps": 180_000, "psi": 0.005, "repopulate_every": 2_500, "q_thresh": 0.0},
    "rope": {"steps": 1_580_000, "psi": 0.005, "repopulate_every": 390_000, "q_thresh": 0.0},
    "kitchen": {"steps": 532_000, "psi": 0.005, "repopulate_every": 14_000, "q_thresh": 0.0},
}

#: the values each preset sets on every environment
PRESETS: dict[str, dict[str, Any]] = {
    # the paper's networks and the authors' optimisation settings (SPEC §4)
    "paper": {"hidden": (512, 512, 512), "batch_size": 1024, "expert_fraction": 0.125, "gamma": 0.99, "tau": 0.2,
              "alpha": 0.05, "lr": 1e-3, "buffer_size": 1_000_000, "updates_per_episode": 10, "rl_scale": 0.001,
              "action_l2": 0.001, "relabel_window": -1, "final_eval_train_episodes": 100},
    # small networks that learn within minutes on 2 CPU cores; bf16 "auto": on where the CPU multiplies bf16
    # natively; the RL actor loss divided by mean |Q| with psi ten times the paper's keeps imitation's weight
    "cpu": {"hidden": (256, 256), "batch_size": 256, "gamma": 0.98, "tau": 0.05, "rl_scale": 0.001,
            "q_normalize": True, "updates_per_episode": 20, "bf16": "auto", "actor_avg": 0.001, "psi": 0.05,
            "final_eval_train_episodes": 100},
}

#: the cpu preset per environment (each version its own), over the paper's p and Q_thresh (it sets its own
#: steps and psi)
CPU_ENV: dict[str, dict[str, Any]] = {
    "pick": {"steps": 50_000, "eval_every": 5_000},
    # the authors' maze takes the appendix maze's values but its symmetry augmentation (its layouts have none),
    # at the paper's 473k env steps (about 30 minutes a run with a core to itself: results/README.md)
    "maze": {"steps": 473_000, "eval_every": 15_000, "eval_episodes": 30, "eval_train_episodes": 10, "psi": 0.01,
             "relabel_normalize": False, "q_thresh": -13.0, "rl_scale": 0.1, "bf16": False},
    "bin": {"steps": 100_000, "eval_every": 10_000},
    "hollow": {"steps": 100_000, "eval_every": 10_000},
    # the anchored ropes: the authors' no-op poke within 0.1 of the subgoal; rope-v2 at the authors' 15k pokes
    "rope": {"steps": 15_000, "eval_every": 1_500, "eval_episodes": 30, "eval_train_episodes": 10,
             "repopulate_every": 5_000, "noop_within": 0.1},
    "rope-v1": {"steps": 40_000, "eval_every": 4_000, "repopulate_every": 10_000, "noop_within": 0.1},
    # the authors' kitchen trains from one start: one train episode tells a deterministic policy's success
    # there; its 289-step episodes get 200 gradient updates each (why: docs/learning.md)
    "kitchen": {"steps": 60_000, "eval_every": 15_000, "eval_episodes": 30, "eval_train_episodes": 1,
                "final_eval_train_episodes": 1, "updates_per_episode": 200},
    "maze-v0": {"steps": 150_000, "eval_every": 15_000, "eval_episodes": 30, "eval_train_episodes": 10, "psi": 0.01,
                "relabel_normalize": False, "q_thresh": -13.0, "rl_scale": 0.1, "bf16": False, "augment": "dihedral"},
    "rope-v0": {"steps": 40_000, "eval_every": 4_000, "repopulate_every": 10_000},
    "kitchen-v0": {"steps": 150_000, "eval_every": 15_000, "eval_episodes": 30, "eval_train_episodes": 10},
}

_FETCH_GAIL = {"norm_inputs": "demos", "gan_beta1": 0.5, "expert_fraction": 0.5, "rl_scale": 0.3}
#: the cpu preset per (environment, imitation term), over CPU_ENV; bin and hollow take pick's GAIL values (the
#: same arm, observation layout and kind of scripted expert)
CPU_ENV_IL: dict[tuple[str, str], dict[str, Any]] = {
    ("pick", "irl"): _FETCH_GAIL, ("bin", "irl"): _FETCH_GAIL, ("hollow", "irl"): _FETCH_GAIL,
}


#: the cpu preset per algorithm, over CPU_ENV_IL: PEAR cuts each demo into one segment (why: docs/learning.md,
#: "Presets"); the no-margin ablations follow it, so that they differ from PEAR in the margin term alone
CPU_ALGO: dict[str, dict[str, Any]] = {
    algo: {"relabel": "single"} for algo in ("pear-irl", "pear-bc", "pear-irl-no-margin", "pear-bc-no-margin")}

#: the cpu preset per (environment, algorithm), last: on the authors' maze PEAR's low level also learns each
#: whole episode and each demo under its final goal, as the authors' code did (why: docs/learning.md, "Presets")
CPU_ENV_ALGO: dict[tuple[str, str], dict[str, Any]] = {
    ("maze", algo): {"low_full_episode": True} for algo in CPU_ALGO}


def preset_values(preset: str, algo: str, env: str, il: str, builds_once: bool) -> dict[str, Any]:
    """The values a preset sets on one env: its own (PRESETS), then the paper's per-env ones (all of them for
    ``paper``; only p and Q_thresh for ``cpu``, which then adds CPU_ENV, CPU_ENV_IL, CPU_ALGO and CPU_ENV_ALGO). An
    algorithm that builds D_g once (``builds_once``) keeps p = 0."""
    values = dict(PRESETS[preset])
    paper = dict(PAPER_ENV.get(family(env), {}))
    if preset == "cpu":
        paper = {k: v for k, v in paper.items() if k in ("repopulate_every", "q_thresh")}
    if builds_once:
        paper.pop("repopulate_every", None)
    values.update(paper)
    if preset == "cpu":
        values.update(CPU_ENV.get(env, {}))
        values.update(CPU_ENV_IL.get((env, il), {}))
        values.update(CPU_ALGO.get(algo, {}))
        values.update(CPU_ENV_ALGO.get((env, algo), {}))
    return values


def resolve(algo: str, env: str, preset: str = "cpu", overrides: dict[str, Any] | None = None,
            device: str = "cpu") -> TrainConfig:
    """Defaults <- the algorithm's values <- the preset's values on this env <- overrides (flat or dotted; a
    relabel field the resolved mode ignores is a usage error); ``bf16="auto"`` resolves to whether ``device``
    multiplies bf16 natively."""
    if algo not in ALGOS:
        raise UsageError(f"unknown algo {algo!r}; choose one of: {', '.join(ALGOS)}")
    if preset not in PRESETS:
        raise UsageError(f"unknown preset {preset!r}; choose one of: {', '.join(PRESETS)}")
    if family(env) in ALGOS[algo].not_on:
        raise UsageError(f"{algo} does not run on {env}: {ALGOS[algo].why_not}")
    overrides = flatten(overrides or {})
    algo_values = ALGOS[algo].values
    il = overrides.get("il", algo_values.get("il", TrainConfig().imitation.term))
    values: dict[str, Any] = {"algo": algo, "env": env, "preset": preset, **algo_values}
    values.update(preset_values(preset, algo, env, il, builds_once=algo_values.get("repopulate_every") == 0))
    values.update(overrides)
    if values.get("bf16") == "auto":
        values["bf16"] = bf16_native(torch.device(device))
    return check_applies(TrainConfig.from_dict(coerce(values)), overrides)
