"""Run folders as a report reads them: one :class:`Run` per folder (config, metrics rows, provenance), checked
for the numbers a report draws; its label (the algorithm and the fields that differ from its preset), the
name tables and legends show for it (what the method is: "PEAR-IRL · one segment"), its env label, and the
paper's number for it.

A run folder is what ``pear train`` writes: ``config.json`` (with ``algo``, ``env``, ``seed``),
``metrics.jsonl`` (one row per point of the evaluation grid, ``env_steps`` and ``test_success`` at least),
``env.json`` (the env options from the demo file) and ``provenance.json`` (revision, versions, machine);
older runs lack the last two.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from pear.errors import DataError, UsageError
from pear.learn.run_folder import CONFIG, DEMOS_FILE, ENV_FILE, METRICS, PROVENANCE, read_json, recorded_env


@dataclass
class Run:
    path: Path
    env: str
    algo: str
    seed: int
    rows: list[dict[str, Any]]
    #: the entries of provenance.json, one per start ([] for older runs)
    provenance: list[dict[str, Any]] = field(default_factory=list)
    #: how its config cut the demos into subgoals (:func:`cut_name`; "" for a method without subgoals)
    cut: str = ""

    @property
    def method(self) -> str:
        """The name tables, figures and legends show: what the method is (:func:`method_name`)."""
        return method_name(self.algo, self.cut)

    def series(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        """(env steps, values) over the grid and the final evaluation; ``relabel/<stat>`` reads the statistics
        of every re-population of D_g instead (the metrics rows' relabel entries)."""
        if key.startswith(RELABEL_PREFIX):
            entries = relabel_entries(self)
            return (np.array([e["env_steps"] for e in entries], dtype=float),
                    np.array([e[key[len(RELABEL_PREFIX):]] for e in entries], dtype=float))
        rows = [r for r in self.rows if r.get(key) is not None]
        return (np.array([r["env_steps"] for r in rows], dtype=float),
                np.array([r[key] for r in rows], dtype=float))

    def final(self, key: str = "test_success") -> float:
        rows = [r for r in self.rows if key in r]
        if not rows:
            raise DataError(f"{self.path}: no {key!r} in metrics.jsonl")
        finals = [r for r in rows if r.get("final")]
        return float((finals or rows)[-1][key])


RELABEL_PREFIX = "relabel/"


def relabel_entries(run: Run) -> list[dict[str, Any]]:
    """The statistics of each re-population of D_g, in order (runs from before they were logged: [])."""
    return [e for r in run.rows for e in r.get("relabel", [])]


def load_run(path: str | Path) -> Run:
    """Read one run folder (config.json + metrics.jsonl); DataError for a file that is cut, binary, not
    JSON, or whose rows do not hold the numbers a report draws (a NaN or an out-of-range success rate)."""
    path = Path(path)
    cfg_file, met_file = path / CONFIG, path / METRICS
    if not cfg_file.is_file() or not met_file.is_file():
        raise UsageError(f"{path} is not a run folder (needs {CONFIG} and {METRICS})")
    cfg = read_json(cfg_file)
    if not isinstance(cfg, dict):
        raise DataError(f"{cfg_file}: not a config (a JSON object of fields)")
    try:
        text = met_file.read_bytes().decode("utf-8")
        rows = [json.loads(line) for line in text.splitlines() if line.strip()]
    except (ValueError, UnicodeDecodeError) as exc:
        raise DataError(f"{met_file}: unreadable ({' '.join(str(exc).split())})") from None
    if not rows:
        raise DataError(f"{met_file} holds no evaluation rows")
    for i, row in enumerate(rows, 1):
        problem = _row_problem(row)
        if problem:
            raise DataError(f"{met_file} row {i}: {problem}")
    seed = cfg.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise DataError(f"{cfg_file}: seed is {seed!r}, not an integer")
    prov: list[dict[str, Any]] = []
    if (path / PROVENANCE).exists():
        starts = read_json(path / PROVENANCE)
        if not isinstance(starts, dict) or not isinstance(starts.get("starts"), list):
            raise DataError(f"{path / PROVENANCE}: not a provenance record (a JSON object with a starts list)")
        prov = [s for s in starts["starts"] if isinstance(s, dict)]
    cfg["env"] = recorded_env(path, str(cfg.get("env")))
    label = algo_label(cfg, cfg_file, demo_diffs(path, cfg["env"]))
    return Run(path, env_label(path, cfg["env"]), label, seed, rows, prov, cut=run_cut(cfg))


#: the numbers of a metrics row a report reads: (key, lowest, highest, may be null)
_ROW_NUMBERS = (("env_steps", 0, math.inf, False), ("test_success", 0.0, 1.0, False), ("train_success", 0.0, 1.0, True),
                ("nonstationarity", 0.0, math.inf, True), ("wall_time", 0.0, math.inf, True))


def _row_problem(row: Any) -> str | None:
    """What is wrong with one metrics row for a report, or None."""
    if not isinstance(row, dict):
        return f"{row!r} is not a row (a JSON object)"
    for key, lo, hi, nullable in _ROW_NUMBERS:
        if key not in row and key not in ("env_steps", "test_success"):
            continue
        v = row.get(key)
        if v is None and nullable:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            return f"{key} is {v!r}, expected a number in [{lo}, {hi}]"
    entries = row.get("relabel", [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        return f"relabel is {entries!r}, expected a list of re-population statistics"
    for e in entries:
        for key in ("env_steps", "subgoals_mean", "segment_mean"):
            v = e.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                return f"relabel entry {key} is {v!r}, expected a number >= 0"
    return None


def env_label(path: Path, env: str) -> str:
    """The env name, with the run's env options when it had any (``maze+goal_mode=fixed``), so that runs
    on different variants of one env are never pooled as seeds of the same curve."""
    env_file = path / ENV_FILE
    if not env_file.exists():
        return env
    recorded = read_json(env_file)
    kwargs = recorded.get("env_kwargs") or {} if isinstance(recorded, dict) else None
    if not isinstance(kwargs, dict):
        raise DataError(f"{env_file}: no env_kwargs object")
    return "+".join([env, *(f"{k}={v}" for k, v in sorted(kwargs.items()))])


#: config fields that do not change what is learned, so seeds pool across them (bf16 autocast: docs/learning.md);
#: every other field that differs from the preset names a variant
NOT_VARIANT = frozenset({"seed", "demos", "threads", "bf16", "eval_every", "eval_episodes", "eval_train_episodes",
                         "final_eval_episodes", "final_eval_train_episodes", "snapshots", "eval_async"})


def demo_diffs(path: Path, env: str) -> list[str]:
    """How the run's demos differ from the env's standard collection (``noisy_share=0.25,std=0.3``; on the
    kitchen, whose standard demos are noisy, plain ones are ``noisy_share=0``), read from its ``demos.json``;
    [] without one. The file's path is no variant: the same demos lie elsewhere on another machine."""
    demos_file = path / DEMOS_FILE
    if not demos_file.exists():
        return []
    args = read_json(demos_file)
    args = args.get("env_args") if isinstance(args, dict) else None
    if not isinstance(args, dict):
        raise DataError(f"{demos_file}: no env_args object (the demo file's collection settings)")
    from pear.envs import resolve
    from pear.learn.config import spelled

    try:
        standard = resolve(env).standard_noise()
    except UsageError:  # an env this install does not have: plain collection is its standard
        standard = (0.0, 0.0)
    share, std = args.get("noisy_share") or 0.0, args.get("noise_std") or 0.0
    if (share, std if share else 0.0) == standard:
        return []
    return [f"noisy_share={spelled(share)},std={spelled(std)}" if share else "noisy_share=0"]


def algo_label(cfg: dict[str, Any], source: Path | str = CONFIG, extra: Iterable[str] = ()) -> str:
    """The algo name, with the config fields that differ from its preset (``pear-irl+il_high=bc``, flat
    names) and ``extra`` differences (the demos'), so that a tuned or ablated run is never pooled with the
    preset's seeds. A config whose values fail their fields' types, choices or ranges is bad data
    (DataError naming ``source``)."""
    from pear.learn.config import TrainConfig, spelled  # lazy: the learning core imports torch
    from pear.learn.presets import resolve

    algo = str(cfg.get("algo"))
    try:
        # a field missing from a run's config did not exist when it ran: it ran at the field's default (the
        # behaviour before the field), whatever the preset sets now, as loading the config also reads it
        run = TrainConfig.from_dict(cfg).flat()
    except UsageError as exc:
        raise DataError(f"{source}: {exc}") from None
    try:
        base = resolve(algo, run["env"], run["preset"]).flat()
    except UsageError:  # an env the presets do not know (a custom env, a variant name): the plain algo
        return "+".join([algo, *extra])
    diffs = sorted([f"{k}={spelled(run[k])}" for k in run if k not in NOT_VARIANT and run[k] != base[k]] + list(extra))
    if run["preset"] != TrainConfig.preset:  # another preset's run is a variant of the default preset's, never its seed
        diffs.insert(0, f"preset={run['preset']}")
    return "+".join([algo, *diffs])


#: the relabel fields that together are one factor of a PEAR method, its cut of the demos into subgoals
CUT_FIELDS = frozenset({"relabel", "relabel_reach", "relabel_window", "window"})

#: what each algorithm is called in tables, figures and legends (the paper's names; `pear algos` says more)
ALGO_NAMES = {"pear-irl": "PEAR-IRL", "pear-bc": "PEAR-BC", "pear-irl-no-margin": "PEAR-IRL without margin",
              "pear-bc-no-margin": "PEAR-BC without margin", "pear-rpl": "PEAR-IRL on RPL's subgoals", "rpl": "RPL",
              "hier": "HIER", "hier-neg": "HIER-NEG", "hac": "HAC", "hac-demos": "HAC with demos",
              "hbc": "hierarchical BC", "flat": "flat SAC+HER", "her-bc": "SAC+HER with BC", "bc": "BC",
              "dac": "DAC", "raps": "RAPS"}


def cut_name(flat: dict[str, Any]) -> str:
    """How a config's relabeling cuts each demo into subgoals, in words: "one segment", "window c (authors'
    code)" (adaptive, whose cap of c steps fires first), "adaptive (reach 20)" (no cap), "fixed window of 3"."""
    mode = flat.get("relabel")
    if mode == "single":
        return "one segment"
    if mode == "fixed":
        return f"fixed window of {flat.get('window') or 'c'}"
    if mode != "adaptive":
        return ""
    cap, reach = flat.get("relabel_window", 0), flat.get("relabel_reach", 0)
    if cap == 0 and not reach:
        return "window c (authors' code)"
    return f"adaptive ({f'reach {reach}' if reach else 'Q_thresh'})" + ("" if cap == -1 else f", window {cap or 'c'}")


def run_cut(cfg: dict[str, Any]) -> str:
    """:func:`cut_name` of a run's config (already checked by :func:`algo_label`)."""
    from pear.learn.config import TrainConfig

    return cut_name(TrainConfig.from_dict(cfg).flat())


def method_name(label: str, cut: str = "") -> str:
    """A label as tables and legends show it: the algorithm's name, a PEAR method's cut and the label's other
    changed fields (``pear-irl+psi=0.1+relabel=adaptive`` -> "PEAR-IRL · window c (authors' code) · psi=0.1")."""
    algo, *diffs = label.split("+")
    rest = [("paper preset" if d == "preset=paper" else d) for d in diffs if d.split("=", 1)[0] not in CUT_FIELDS]
    parts = [ALGO_NAMES.get(algo, algo)] + ([cut] if cut and algo.startswith("pear-") else [])
    return " · ".join(parts + ([", ".join(rest)] if rest else []))


def find_runs(roots: Iterable[str | Path]) -> list[Run]:
    """Run folders at or below the given paths (each holding metrics.jsonl), each folder once however many of
    the paths reach it."""
    runs: list[Run] = []
    seen: set[Path] = set()
    for root in roots:
        root = Path(root)
        if not root.exists():
            raise UsageError(f"no such folder: {root}")
        folders = [root] if (root / METRICS).exists() else sorted(p.parent for p in root.rglob(METRICS))
        for f in folders:
            if f.resolve() not in seen:
                seen.add(f.resolve())
                runs.append(load_run(f))
    if not runs:
        raise UsageError(f"no run folders found (folders with {CONFIG} and {METRICS})")
    return runs


#: end-of-training success of the paper's own curves, read by eye (about +-0.03) from the authors' plots
#: (SPEC §6); "≈0" entered as 0. Bin, kitchen and the maze are train success (PAPER_TRAIN_PROTOCOL)
PAPER_SUCCESS: dict[str, dict[str, float]] = {
    "maze": {"pear-irl": 0.84, "pear-bc": 0.57, "rpl": 0.51, "hac": 0.69, "raps": 0.82,
             "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
    "pick": {"pear-irl": 0.92, "pear-bc": 0.16, "rpl": 0.03, "hac": 0.0, "raps": 0.0,
             "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
    "bin": {"pear-irl": 0.79, "pear-bc": 0.15, "rpl": 0.02, "hac": 0.0, "raps": 0.0,
            "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
    "hollow": {"pear-irl": 0.61, "pear-bc": 0.70, "rpl": 0.21, "hac": 0.01, "raps": 0.0,
               "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
    "rope": {"pear-irl": 0.32, "pear-bc": 0.33, "rpl": 0.03, "hac": 0.02,
             "dac": 0.02, "hier": 0.02, "hier-neg": 0.02, "flat": 0.02, "bc": 0.15},
    "kitchen": {"pear-irl": 0.63, "pear-bc": 0.67, "rpl": 0.11, "hac": 0.0, "raps": 0.0,
                "dac": 0.0, "hier": 0.0, "hier-neg": 0.0, "flat": 0.0},
}
#: the envs whose paper numbers are train success: the authors had no held-out rollouts on bin and kitchen, and
#: their maze curve evaluated 5 deterministic episodes an epoch on its training layouts (their rollout code)
PAPER_TRAIN_PROTOCOL = frozenset({"bin", "kitchen", "maze"})


def paper_success(env: str, algo: str) -> float | None:
    """The paper's number for a summary row: the method as the paper ran it, on the env as the paper ran it
    (a variant label such as ``maze+obs_mode=ego`` or ``pear-irl+steps=1000`` has none; PEAR with any cut of
    the demos, ``pear-irl+relabel=adaptive``, and ``pear-irl+preset=paper``, the paper's own settings, have
    the paper's: the paper's text and the authors' code cut differently, and both are PEAR)."""
    base, *diffs = algo.split("+")
    if any(d != "preset=paper" and not (base.startswith("pear-") and d.split("=", 1)[0] in CUT_FIELDS) for d in diffs):
        return None
    return PAPER_SUCCESS.get(env, {}).get(base)


#: which cut the paper's numbers come from, said wherever they stand beside a PEAR row
PAPER_NOTE = ("the paper's number (its PEAR curves' end, read by eye, ±0.03; † train success: the authors "
              "evaluated on training configurations there) stands beside every cut of PEAR: the paper's text cuts "
              "adaptively without a cap, the authors' code, which made its curves, caps each segment at c steps "
              "(\"window c (authors' code)\")")


def paper_envs() -> list[str]:
    """The paper's six envs at their current versions (the registry's un-suffixed short names), in the paper's
    order: the envs an average over envs covers (older versions are reported apart)."""
    from pear.envs import REGISTRY, family

    return sorted((n for n in REGISTRY if family(n) == n and n in PAPER_SUCCESS), key=paper_order)


def value_key(value: str) -> tuple[int, float, str]:
    """Sort key of a field's value: numbers in numeric order (-14 < -10 < -5; 1000 < 5000 < 20000), then text,
    by the first number in it ("fixed window of 3" < "... of 10" < "... of c")."""
    try:
        return (0, float(value), "")
    except ValueError:
        number = re.search(r"-?\d+(?:\.\d+)?", value)
        return (1, float(number[0]) if number else math.inf, value)


def paper_order(name: str) -> tuple[int, str, tuple]:
    """Sort key of an env or algorithm label: the paper's order (maze, pick, bin, hollow, rope, kitchen, each
    version of a task beside it;
    PEAR-IRL, PEAR-BC, then the baselines), then by the changed fields, their values in numeric order where
    they are numbers (q_thresh=-14 before -5)."""
    from pear.envs import family
    from pear.learn.algos import ALGOS

    order = [*PAPER_SUCCESS, *ALGOS]
    base, *diffs = name.split("+")
    fields = tuple((k, value_key(v)) for k, _, v in (d.partition("=") for d in diffs))
    task = family(base)  # every version of a task beside it, the newest first (rope, rope-v0)
    return (order.index(task) if task in order else len(order), base, fields)


def group(runs: list[Run]) -> dict[tuple[str, str], list[Run]]:
    """(env, label) -> its runs, one per seed, in the paper's order. A second run of the same config and seed
    (an ablation whose value equals the preset's) is not another seed: the first in ``runs`` counts (the
    report's first root), and :func:`repeats` names the others."""
    out: dict[tuple[str, str], dict[int, Run]] = {}
    for r in runs:
        out.setdefault((r.env, r.algo), {}).setdefault(r.seed, r)
    keys = sorted(out, key=lambda k: (paper_order(k[0]), paper_order(k[1])))
    return {k: [out[k][s] for s in sorted(out[k])] for k in keys}


def repeats(runs: list[Run]) -> dict[tuple[str, str], list[tuple[int, Path, Path]]]:
    """(env, label) -> (seed, the run that counts, the repeat) for every run of a config and seed already
    counted: same config, same seed, another folder."""
    counted = {(k, r.seed): r for k, members in group(runs).items() for r in members}
    out: dict[tuple[str, str], list[tuple[int, Path, Path]]] = {}
    for r in runs:
        first = counted[((r.env, r.algo), r.seed)]
        if first is not r:
            out.setdefault((r.env, r.algo), []).append((r.seed, first.path, r.path))
    return out


def cpu_seconds(run: Run) -> float | None:
    """CPU seconds of a run over all its starts (trainer and evaluation children), from provenance.json;
    None where a start did not record them."""
    values = [s.get("cpu_seconds") for s in run.provenance]
    return float(sum(values)) if values and all(v is not None for v in values) else None
