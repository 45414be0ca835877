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

:func:`load_suite` checks every key and value of the file (types, envs and algorithms of the registry, each
job's demos a table or an env, of the job's env id), and :func:`suite_jobs` the env an existing demo file
records, so that a bad suite fails with one line before any job starts.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any, Callable

import pear.envs
from pear.envs import EnvEntry
from pear.errors import DataError, PearError, UsageError
from pear.learn.algos import ALGOS
from pear.splits import MAX_SEED, SPLIT_SIZE
from pear.workflows.sweep import Job, Prepare

#: a demo file's `pear collect` defaults
DEMO_DEFAULTS = {"episodes": 100, "seed": 0}
#: a name that becomes part of a file or folder name (a variant, a demo file)
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")

Check = tuple[str, Callable[[Any], bool]]


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _number(value: Any) -> bool:
    return _integer(value) or (isinstance(value, float) and math.isfinite(value))


def _plain(value: Any) -> bool:
    return isinstance(value, str) and NAME.fullmatch(value) is not None


def _text(value: Any) -> bool:
    return isinstance(value, str) and bool(value)


def _some(check: Callable[[Any], bool]) -> Callable[[Any], bool]:
    """One value, or a non-empty list of them (a list expands into one job per value)."""
    return lambda v: check(v) or (isinstance(v, list) and bool(v) and all(check(x) for x in v))


def _settings(value: Any) -> bool:
    """A table of `--set` values: each a string, number or boolean, or a list of them (written a,b,c), under
    a name that reads back from key=value."""
    scalar = lambda v: isinstance(v, (str, bool)) or _number(v)
    return isinstance(value, dict) and all(k and "=" not in k and (scalar(v) or (isinstance(v, list) and all(
        scalar(x) for x in v))) for k, v in value.items())


#: what each key of a [[jobs]] table and of a [demos.NAME] table takes, in the words of an error line
JOB_TYPES: dict[str, Check] = {
    "env": ("an env's short name or a list of them", _some(_text)),
    "algo": ("an algorithm or a list of them", _some(_text)),
    "seed": ("an integer or a list of integers", _some(_integer)),
    "variant": ("a name of letters, digits, '.', '_' and '-'", _plain),
    "demos": ("a name of letters, digits, '.', '_' and '-'", _plain),
    "set": ("a table of values (strings, numbers, booleans or lists of them)", _settings),
    "preset": ("a preset's name", _text),
}
DEMO_TYPES: dict[str, Check] = {
    "env": ("an env's name", _text),
    "episodes": (f"an integer in [1, {SPLIT_SIZE}]", lambda v: _integer(v) and 1 <= v <= SPLIT_SIZE),
    "seed": (f"an integer in [0, {MAX_SEED}]", lambda v: _integer(v) and 0 <= v <= MAX_SEED),
    "noisy_share": ("a number in [0, 1]", lambda v: _number(v) and 0 <= v <= 1),
    "noise_std": ("a number >= 0", lambda v: _number(v) and v >= 0),
    "set": ("a table of env options (strings, numbers, booleans or lists of them)", _settings),
}
TOP_TYPES: dict[str, Check] = {
    "description": ("a string", lambda v: isinstance(v, str)),
    "preset": ("a preset's name", _text),
    "jobs": ("a list of [[jobs]] tables", lambda v: isinstance(v, list)),
    "demos": ("a table of [demos.NAME] tables", lambda v: isinstance(v, dict)),
}
JOB_KEYS, DEMO_KEYS = frozenset(JOB_TYPES), frozenset(DEMO_TYPES)


def _shown(value: Any) -> str:
    """A value as an error line shows it: TOML-like, on one line, odd characters escaped, cut short."""
    text = json.dumps(value, default=str)
    return text if len(text) <= 60 else text[:57] + "..."


def _check_types(where: str, table: dict[str, Any], types: dict[str, Check]) -> None:
    for key, value in table.items():
        what, ok = types[key]
        if not ok(value):
            raise UsageError(f"{where}: {key} {_shown(value)} is not {what}")


def _listed(value: Any) -> list[Any]:
    return list(value) if isinstance(value, list) else [value]


def load_suite(path: str | Path) -> dict[str, Any]:
    """The suite file as data, every key and value checked before a job reads one: UsageError (DataError for
    a file that is no TOML) naming the file, the table and the key of the first problem."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"no suite file {path}")
    try:
        suite = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: not a suite (TOML: {exc})") from None
    unknown = set(suite) - set(TOP_TYPES)
    if unknown:
        raise UsageError(f"{path}: unknown key(s) {', '.join(sorted(unknown))} (known: description, preset, jobs, demos)")
    _check_types(str(path), suite, TOP_TYPES)
    if not suite.get("jobs"):
        raise UsageError(f"{path}: no [[jobs]]")
    tables = suite.get("demos", {})
    for name, table in tables.items():
        _check_demo_table(f"{path}: [demos.{name}]", name, table)
    for i, table in enumerate(suite["jobs"], 1):
        _check_job(f"{path}: [[jobs]] number {i}", table, tables)
    return suite


def _check_demo_table(where: str, name: str, table: Any) -> None:
    """A [demos.NAME] table: its keys, their types, an env of the registry and options that env takes."""
    if not isinstance(table, dict):
        raise UsageError(f"{where} is {_shown(table)}, not a table")
    if not _plain(name):
        raise UsageError(f"{where}: a demo file's name is letters, digits, '.', '_' and '-' (data/NAME_demos.h5)")
    bad = set(table) - DEMO_KEYS
    if bad or "env" not in table:
        raise UsageError(f"{where} needs env" + (f"; unknown key(s) {', '.join(sorted(bad))}" if bad else ""))
    _check_types(where, table, DEMO_TYPES)
    if "noise_std" in table and "noisy_share" not in table:
        raise UsageError(f"{where}: noise_std needs noisy_share (the share of the attempts it is added to)")
    share, std = _noise(table) or (0, 0)
    if (share > 0) != (std > 0):
        raise UsageError(f"{where}: noisy_share {share} with noise_std {std}: noisy demos need both above 0, "
                         f"plain ones noisy_share 0")
    entry = _env(where, "env", table["env"])
    if table.get("set"):
        try:
            pear.envs.check_options(entry.name, table["set"], render=False)
        except UsageError as exc:
            raise UsageError(f"{where}: set: {exc}") from None


def _noise(table: dict[str, Any]) -> tuple[float, float] | None:
    """(noisy_share, noise_std) a [demos.NAME] table asks for (std 0.3 where it gives none), or None: the
    env's standard collection."""
    if "noisy_share" not in table:
        return None
    share = table["noisy_share"]
    return share, table.get("noise_std", 0.3 if share else 0.0)


def _env(where: str, key: str, name: str) -> EnvEntry:
    """The registry's entry of an env name (short name or id); UsageError naming the key otherwise."""
    try:
        return pear.envs.resolve(name)
    except UsageError as exc:
        raise UsageError(f"{where}: {key} {_shown(name)}: {exc}") from None


def _check_job(where: str, table: Any, demo_tables: dict[str, dict[str, Any]]) -> None:
    """A [[jobs]] table: its keys, their types, envs and algorithms that exist, and demos of the job's env
    (by its registry id, so a demo file of one version of a task never feeds another)."""
    if not isinstance(table, dict):
        raise UsageError(f"{where} is {_shown(table)}, not a table")
    bad = set(table) - JOB_KEYS
    if bad or not {"env", "algo", "seed"} <= set(table):
        raise UsageError(f"{where} needs env, algo and seed"
                         + (f"; unknown key(s) {', '.join(sorted(bad))}" if bad else ""))
    _check_types(where, table, JOB_TYPES)
    for algo in _listed(table["algo"]):
        if algo not in ALGOS:
            raise UsageError(f"{where}: unknown algo {_shown(algo)}; choose one of: {', '.join(ALGOS)}")
    demos, source, made = table.get("demos"), None, ""
    if demos in demo_tables:
        source = _env(where, "demos", demo_tables[demos]["env"])
        made = f"[demos.{demos}] collects env {demo_tables[demos]['env']}"
    elif demos is not None:
        if demos not in pear.envs.REGISTRY:
            raise UsageError(f"{where}: demos {_shown(demos)} is neither a [demos.{demos}] table nor an env")
        source, made = pear.envs.REGISTRY[demos], f"the standard collection of env {demos}"
    for env in _listed(table["env"]):
        entry = _env(where, "env", env)
        if entry.name != env:
            raise UsageError(f"{where}: env {_shown(env)} is an id; a suite names an env by its short name "
                             f"({entry.name}), as its run folders do")
        if source is not None and source.env_id != entry.env_id:
            raise UsageError(f"{where}: demos {_shown(demos)} are demos of {source.env_id} ({made}), but env {env} "
                             f"is {entry.env_id}")


def _check_demo_file(where: str, path: str, env: str, recorded: dict[str, dict[str, Any]]) -> None:
    """An existing demo file's recorded env (only its env_args are read, once per file) is ``env``."""
    from pear.data.hdf5 import read_env_args
    from pear.learn.demo_files import check_env_version

    try:
        if path not in recorded:
            recorded[path] = read_env_args(path)
        check_env_version(path, recorded[path], env)
    except PearError as exc:
        raise type(exc)(f"{where}: {exc}") from None


def _set_text(key: str, value: Any) -> str:
    if isinstance(value, bool):
        value = str(value).lower()
    elif isinstance(value, list):
        value = ",".join(str(v) for v in value)
    return f"{key}={value}"


def suite_entries(suite: dict[str, Any]) -> list[dict[str, Any]]:
    """Every job of a suite, expanded: dicts with env, algo, seed, variant, demos (name), sets, preset, name and
    number (of its [[jobs]] table, from 1)."""
    out = []
    for number, table in enumerate(suite["jobs"], 1):
        for seed, env, algo in itertools.product(_listed(table["seed"]), _listed(table["env"]), _listed(table["algo"])):
            variant = table.get("variant")
            name = f"{algo}-{env}{'-' + variant if variant else ''}-s{seed}"
            out.append({"name": name, "number": number, "env": env, "algo": algo, "seed": seed, "variant": variant,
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
    noise = _noise(opts)
    if noise:  # noisy_share = 0 is plain demos, also where the env's standard collection has noise
        args += ["--noisy-share", str(noise[0]), "--noise-std", str(noise[1])]
    for k, v in opts.get("set", {}).items():
        args += ["--set", _set_text(k, v)]
    return Prepare(str(path), tuple(args))


def suite_jobs(path: str | Path, out: str | Path, *, data: str | Path = "data", threads: int | None = None) -> list[Job]:
    """The suite's jobs as sweep Jobs, one run folder each under ``out``; ``threads`` adds --set threads=N. A
    demo file that exists already must hold demos of its jobs' envs (UsageError, DataError for one that is
    no demo file)."""
    suite = load_suite(path)
    out, data, cwd = Path(out).resolve(), Path(data).resolve(), str(Path.cwd())
    jobs = []
    recorded: dict[str, dict[str, Any]] = {}
    for e in suite_entries(suite):
        prep = demo_prepare(suite, e["demos"], data)
        if Path(prep.path).is_file():
            _check_demo_file(f"{path}: [[jobs]] number {e['number']}: demos {_shown(e['demos'])}", prep.path,
                             e["env"], recorded)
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
