"""Suites: a campaign of `pear train` jobs written as data (a TOML file), run by `pear sweep --suite`.

A suite file names its jobs and the demo files they read::

    description = "PEAR-IRL and PEAR-BC on every env, three seeds"
    preset = "cpu"                      # every job's --preset (default cpu)

    [[jobs]]                            # a list value expands: seed, then env, then algo (seed-major)
    env = ["pick", "maze"]
    algo = ["pear-irl", "pear-bc"]
    seed = [0, 1, 2]
    variant = "adaptive"                # optional: the run is <algo>-<env>[-<variant>]-s<seed>
    demos = "maze_noisy25"              # optional: data/<demos>_demos.h5 (default data/<env>_demos.h5)
    set = { relabel = "adaptive", relabel_reach = 20 }  # optional: --set overrides

    [demos.maze_noisy25]                # how a named demo file is made (`pear collect` options)
    env = "maze"
    noisy_share = 0.25
    noise_std = 0.3

A demo file no ``[demos.*]`` table names is ``pear collect --env ENV --episodes 100 --seed 0``, the env's
standard collection (on the kitchen, noise on every expert action: its one start would repeat one demo). Each job
collects its demo file first if it is missing, under a lock beside the file, so the first job of a suite
that needs it makes it, once, on whichever machine runs it first (the data folder must be shared, as
the run folders are).
"""

from __future__ import annotations

import itertools
import tomllib
from pathlib import Path
from typing import Any

from pear.errors import DataError, UsageError
from pear.workflows.sweep import Job, Prepare

#: the keys of a [[jobs]] table, and of a [demos.NAME] table
JOB_KEYS = frozenset({"env", "algo", "seed", "variant", "demos", "set", "preset"})
DEMO_KEYS = frozenset({"env", "episodes", "seed", "noisy_share", "noise_std", "set"})
#: a demo file's `pear collect` defaults
DEMO_DEFAULTS = {"episodes": 100, "seed": 0}


def _listed(value: Any) -> list[Any]:
    return list(value) if isinstance(value, list) else [value]


def load_suite(path: str | Path) -> dict[str, Any]:
    """The suite file as data, its keys checked; UsageError naming the first problem (missing file, TOML
    error, unknown key, a job without env/algo/seed)."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"no suite file {path}")
    try:
        suite = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: not a suite (TOML: {exc})") from None
    unknown = set(suite) - {"description", "preset", "jobs", "demos"}
    if unknown:
        raise UsageError(f"{path}: unknown key(s) {', '.join(sorted(unknown))} (known: description, preset, jobs, demos)")
    if not suite.get("jobs"):
        raise UsageError(f"{path}: no [[jobs]]")
    for i, table in enumerate(suite["jobs"], 1):
        bad = set(table) - JOB_KEYS
        if bad or not {"env", "algo", "seed"} <= set(table):
            raise UsageError(f"{path}: [[jobs]] number {i} needs env, algo and seed"
                             + (f"; unknown key(s) {', '.join(sorted(bad))}" if bad else ""))
    for name, table in suite.get("demos", {}).items():
        bad = set(table) - DEMO_KEYS
        if bad or "env" not in table:
            raise UsageError(f"{path}: [demos.{name}] needs env" + (f"; unknown key(s) {', '.join(sorted(bad))}" if bad else ""))
    return suite


def _set_text(key: str, value: Any) -> str:
    if isinstance(value, bool):
        value = str(value).lower()
    elif isinstance(value, list):
        value = ",".join(str(v) for v in value)
    return f"{key}={value}"


def suite_entries(suite: dict[str, Any]) -> list[dict[str, Any]]:
    """Every job of a suite, expanded: dicts with env, algo, seed, variant, demos (name), sets, preset, name."""
    out = []
    for table in suite["jobs"]:
        for seed, env, algo in itertools.product(_listed(table["seed"]), _listed(table["env"]), _listed(table["algo"])):
            variant = table.get("variant")
            name = f"{algo}-{env}{'-' + variant if variant else ''}-s{seed}"
            out.append({"name": name, "env": env, "algo": algo, "seed": int(seed), "variant": variant,
                        "demos": table.get("demos", env), "preset": table.get("preset", suite.get("preset", "cpu")),
                        "sets": [_set_text(k, v) for k, v in table.get("set", {}).items()]})
    names = [e["name"] for e in out]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise UsageError(f"the suite names two jobs alike: {', '.join(twice[:5])}")
    return out


def demo_prepare(suite: dict[str, Any], demos: str, data: Path) -> Prepare:
    """How to make data/<demos>_demos.h5: its [demos.NAME] table, or the default collection of env NAME."""
    table = dict(suite.get("demos", {}).get(demos, {"env": demos}))
    opts = {**DEMO_DEFAULTS, **table}
    path = data / f"{demos}_demos.h5"
    args = ["-m", "pear_cli", "collect", "--env", str(opts["env"]), "--episodes", str(opts["episodes"]),
            "--seed", str(opts["seed"]), "--out", str(path)]
    if "noisy_share" in opts:  # noisy_share = 0 is plain demos, also where the env's standard collection has noise
        share = opts["noisy_share"]
        args += ["--noisy-share", str(share), "--noise-std", str(opts.get("noise_std", 0.3 if share else 0.0))]
    for k, v in opts.get("set", {}).items():
        args += ["--set", _set_text(k, v)]
    return Prepare(str(path), tuple(args))


def suite_jobs(path: str | Path, out: str | Path, *, data: str | Path = "data", threads: int | None = None) -> list[Job]:
    """The suite's jobs as sweep Jobs, one run folder each under ``out``; ``threads`` adds --set threads=N."""
    suite = load_suite(path)
    out, data, cwd = Path(out).resolve(), Path(data).resolve(), str(Path.cwd())
    jobs = []
    for e in suite_entries(suite):
        prep = demo_prepare(suite, e["demos"], data)
        run_dir = out / e["name"]
        args = ["-m", "pear_cli", "train", "--algo", e["algo"], "--env", e["env"], "--seed", str(e["seed"]),
                "--preset", e["preset"], "--demos", prep.path, "--out", str(run_dir)]
        # threads change the speed, not the run: they are no part of the job's identity (its spec)
        for s in e["sets"] + ([f"threads={threads}"] if threads else []):
            args += ["--set", s]
        spec = {"env": e["env"], "algo": e["algo"], "seed": e["seed"], "preset": e["preset"], "steps": None,
                "demos": prep.path, "sets": e["sets"], "variant": e["variant"]}
        jobs.append(Job(e["name"], str(run_dir), tuple(args), spec, ("--resume",), cwd, (prep,)))
    return jobs
