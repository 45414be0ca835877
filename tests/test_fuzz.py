"""Property-based fuzzing of the `pear` command (hypothesis), run in process through `pear_cli.app.run`.

Four generators: random options of the subcommands (bad numbers, text, paths of the wrong kind, outputs
that are inputs, folders the system refuses), suite files of `pear sweep --suite` (random keys, types and
values), damaged demo files (cut, bit-flipped, NaN, wrong shapes, broken attributes, foreign HDF5, not HDF5
at all) and damaged run folders (cut or binary JSON, NaN and out-of-range values, a torn checkpoint). Every
case must end in

- exit 0 with a valid output (the demo file validates, the picture loads, the report's summary parses ...),
- or a documented nonzero code (pear/errors.py) with exactly one ``error:`` line on stderr,

never an exception out of ``run`` (a traceback), and the bytes of every input unchanged.

The examples are derandomised (the same cases on every run); ``PEAR_FUZZ_EXAMPLES=N`` multiplies the number
of examples and draws new ones each run, for a longer local search; ``PEAR_FUZZ_RECORD=FILE`` appends every
failing case to FILE (JSON lines) and goes on instead of stopping at the first.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
import tomllib
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pear.learn.config import FIELDS
from pear_cli.app import run

from pointmass import ENV, write_demos
from smoke import TINY, as_sets, smoke

#: the exit codes of pear/errors.py
CODES = {0, 1, 2, 3, 4}
SCALE = int(os.environ.get("PEAR_FUZZ_EXAMPLES", "1"))
#: a run of a few seconds on the point mass
SMALL = smoke(TINY, buffer_size=2000)
SMALL_SETS = as_sets(SMALL)
RECORD = os.environ.get("PEAR_FUZZ_RECORD")
#: cases run per test, and exit codes per command, for the summary at the end of the module
COUNTS: dict[str, int] = {}
EXITS: dict[tuple[str, int], int] = {}


def case(name: str, fn, *args) -> None:
    """Run one case; in record mode a failure is written down instead of raised."""
    COUNTS[name] = COUNTS.get(name, 0) + 1
    if not RECORD:
        fn(*args)
        return
    try:
        fn(*args)
    except BaseException as exc:  # noqa: BLE001 (record mode: every kind of failure is a finding)
        if isinstance(exc, KeyboardInterrupt):
            raise
        import traceback
        with open(RECORD, "a") as f:
            argv = next((a for a in args if isinstance(a, list)), None)
            extra = [a for a in args if isinstance(a, (tuple, list)) and a is not argv]
            f.write(json.dumps({"test": name, "argv": [str(a) for a in argv or []], "damage": extra,
                                "error": f"{type(exc).__name__}: {exc}"[:3000],
                                "where": traceback.format_exc().splitlines()[-3:]}, default=str) + "\n")


def fuzz(n: int):
    return settings(max_examples=n * SCALE, deadline=None, derandomize=SCALE == 1, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                           HealthCheck.data_too_large])


# ------------------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """The inputs every case may use: a demo file, a trained run, a maze demo file, a full and a refusing
    folder; the cases run in a scratch working folder (the commands' default outputs land there)."""
    root = tmp_path_factory.mktemp("fuzz")
    w = {"root": root}
    w["demos"] = write_demos(root / "pm.h5", 10)
    cwd = os.getcwd()
    os.chdir(root)
    try:
        w["run"] = root / "run"
        assert run(["train", "--algo", "pear-bc", "--env", ENV, "--demos", str(w["demos"]), "--out", str(w["run"]),
                    "--json", *SMALL_SETS]) == 0
        w["maze"] = root / "maze.h5"
        assert run(["collect", "--env", "maze", "--episodes", "2", "--out", str(w["maze"]), "--json"]) == 0
        w["file"] = root / "plain.txt"
        w["file"].write_text("not a folder\n")
        w["dir"] = root / "a_folder"
        w["dir"].mkdir()
        (w["dir"] / "keep.txt").write_text("keep me\n")
        w["full"] = _tiny_tmpfs(root / "full")
        w["refusing"] = _read_only_mount(root / "ro")
        yield w
    finally:
        os.chdir(cwd)
        for key in ("full", "refusing"):
            if w.get(key):
                subprocess.run(["umount", str(w[key])], capture_output=True)
        counts = ", ".join(f"{k} {v}" for k, v in sorted(COUNTS.items()))
        print(f"\nfuzz cases: {sum(COUNTS.values())} ({counts})")
        exits = ", ".join(f"{cmd} {code}: {n}" for (cmd, code), n in sorted(EXITS.items()))
        print(f"exit codes of the commands run: {exits}")


def _mount(where: Path, options: str) -> Path | None:
    """A tmpfs mounted at ``where`` (root only; None where mounting is not allowed)."""
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return None
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True)
    return where if proc.returncode == 0 else None


def _tiny_tmpfs(where: Path) -> Path | None:
    """A 64 KiB file system: a demo file or a checkpoint does not fit (ENOSPC)."""
    return _mount(where, "size=64k")


def _read_only_mount(where: Path) -> Path | None:
    """A read-only file system (EROFS even for root); as a normal user a folder without write permission."""
    if os.geteuid() != 0:
        where.mkdir()
        where.chmod(0o555)
        return where
    return _mount(where, "ro,size=64k")


def digest(*paths: Path) -> dict[str, str]:
    """sha256 of every file at or under the paths."""
    out = {}
    for p in paths:
        files = [p] if p.is_file() else sorted(q for q in p.rglob("*") if q.is_file()) if p.is_dir() else []
        for f in files:
            out[str(f)] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def scratch(w) -> Path:
    return Path(tempfile.mkdtemp(dir=w["root"], prefix="case-"))


def case_world(w) -> dict:
    """The world's files copied into a fresh folder: a case writes over its own copies only, so that one
    case (an --overwrite into a folder, a train into a run) never changes what the next one starts from."""
    fresh = scratch(w)
    c = dict(w, fresh=fresh)
    for key in ("demos", "maze", "file"):
        c[key] = fresh / w[key].name
        shutil.copy2(w[key], c[key])
    for key in ("run", "dir"):
        c[key] = fresh / w[key].name
        shutil.copytree(w[key], c[key])
    return c


def call(argv: list, capsys) -> tuple[int, str]:
    """Run the CLI in process; the exit code must be documented and a failure exactly one `error:` line."""
    argv = [str(a) for a in argv]
    capsys.readouterr()
    code = run(argv)  # an unexpected exception propagates: hypothesis reports it with the argv
    cap = capsys.readouterr()
    name = " ".join(argv[:2]) if argv[0] in ("dataset", "bench") else argv[0]
    EXITS[(name, code)] = EXITS.get((name, code), 0) + 1
    assert code in CODES, f"exit {code} for {argv}: {cap.err[-2000:]}"
    if code != 0:
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), f"{argv} -> {code}: {cap.err[-2000:]!r}"
    return code, cap.out


# ----------------------------------------------------------------------------------------- strategies
#: numbers a user might type, good and bad, never so large that a valid one runs for long
NUMBERS = st.sampled_from(["-100", "-1", "0", "1", "2", "3", "99", "100", "101", "1000000000000", "-0", "1.5",
                           "nan", "inf", "-inf", "1e308", "", "x", "0x10", " 1", "true", "[]", "null"])
TEXT = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)
VALUE = st.one_of(NUMBERS, TEXT, st.sampled_from(["1,2", "0,0", "-1,4", "16", "16,16", "{}", "[1]", "none"]))
#: config fields whose large values are valid but slow: fuzzed below their cost only
COSTLY = {"steps", "hidden", "batch_size", "buffer_size", "updates_per_episode", "eval_episodes",
          "eval_train_episodes", "final_eval_episodes", "final_eval_train_episodes", "n_demos", "her_k", "eval_every",
          "repopulate_every",
          "levels", "c", "demo_tail", "window", "relabel_window", "threads"}
CHEAP = st.sampled_from(["-100", "-1", "0", "1", "2", "3", "1.5", "nan", "inf", "-inf", "", "x", "[]", "null",
                         "none", "0,0", "-1,4", "2,2"])


@st.composite
def set_item(draw, keys) -> str:
    key = draw(st.sampled_from(keys) | TEXT)
    value = draw(CHEAP if key in COSTLY else VALUE)
    return f"{key}={value}"


def path_kind(w, fresh: Path, suffix: str, extra: dict | None = None):
    """Outputs of every kind: new, existing file, existing folder, below a file, a full disk, a read-only
    folder, an input of the command."""
    kinds = {"new": fresh / f"out{suffix}", "nested": fresh / "a" / "b" / f"out{suffix}", "file": w["file"],
             "dir": w["dir"], "under_file": w["file"] / f"x{suffix}", "dot": Path("."), "empty": Path("")}
    if w["full"]:
        kinds["full"] = w["full"] / f"out{suffix}"
    if w["refusing"]:
        kinds["refusing"] = w["refusing"] / f"out{suffix}"
    kinds.update(extra or {})
    return st.sampled_from(sorted(kinds)).map(kinds.__getitem__)


def options(draw, pairs: dict) -> list[str]:
    """Each option with a probability: ``{"--x": strategy}``; a None strategy is a flag."""
    argv: list[str] = []
    for opt, strategy in pairs.items():
        if draw(st.booleans()):
            if strategy is None:
                argv.append(opt)
            elif isinstance(strategy, st.SearchStrategy):
                value = draw(strategy)
                for v in value if isinstance(value, list) else [value]:
                    argv += [opt, str(v)]
    return argv


def check_output(argv: list[str], out: Path | None) -> None:
    """An exit 0 leaves a valid output."""
    if out is None or not argv:
        return
    from pear.data.hdf5 import validate

    cmd = argv[0]
    if cmd == "collect" and out.suffix == ".h5":
        assert validate(out).ok
    elif cmd == "relabel":
        with h5py.File(out) as f:
            assert f.attrs["num_demos"] >= 1
    elif cmd == "render":
        import matplotlib.image
        assert matplotlib.image.imread(out, format="png").ndim == 3
    elif cmd == "report":
        assert isinstance(json.loads((out / "summary.json").read_text())["rows"], list)
    elif cmd == "train":
        rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
        assert rows and rows[-1].get("final") is True


# ------------------------------------------------------------------------------ the options of each command
COMMANDS = ("train", "collect", "render", "eval", "relabel", "report", "bench_update", "bench_env", "convert", "info",
            "sweep")


@st.composite
def command(draw, world, which: str):
    """Subcommand ``which`` and its options, each valid or not; returns (argv, output path or None, the
    inputs it reads). Every path is in a fresh copy of the world (:func:`case_world`)."""
    w = case_world(world)
    fresh = w["fresh"]
    if which == "train":
        out = draw(path_kind(w, fresh, "", {"run": w["run"], "demos": w["demos"]}))
        demos = draw(st.sampled_from([w["demos"], w["demos"], w["maze"], w["dir"], fresh / "none.h5"]))
        argv = ["train", "--algo", draw(st.sampled_from(["pear-bc", "pear-irl", "flat", "hier", "nope", ""])),
                "--env", draw(st.sampled_from([ENV, ENV, "nope", "tests:Nothing", "pick"])), "--json",
                "--demos", demos, "--out", out, *SMALL_SETS]
        argv += options(draw, {"--steps": CHEAP, "--seed": NUMBERS, "--resume": None, "--preset": st.sampled_from(
            ["cpu", "paper", "x"]), "--set": st.lists(set_item(sorted(FIELDS)), min_size=1, max_size=3),
            "--device": st.sampled_from(["cpu", "auto", "cuda", "tpu", ""])})
        if "paper" in argv:  # the paper's network sizes: valid, but slow; the small sizes stay in force
            argv += SMALL_SETS
        return argv, out, [demos]
    if which == "collect":
        env = draw(st.sampled_from(["maze", "pick", "rope", "nope", ""]))
        out = draw(path_kind(w, fresh, ".h5", {"demos": w["demos"], "maze": w["maze"]}))
        argv = ["collect", "--env", env, "--out", out, "--json", "--max-attempts",
                draw(st.sampled_from(["1", "1", "2", "0", "-1", "x"]))]
        argv += options(draw, {"--episodes": st.sampled_from(["1", "1", "2", "0", "-5", "101", "200", "x", ""]),
                               "--seed": NUMBERS, "--split": st.sampled_from(["train", "valid", "test", "holdout"]),
                               "--resume": None, "--overwrite": None, "--keep-failed": None,
                               "--set": st.lists(st.tuples(st.sampled_from(["goal_mode", "obs_mode", "delta", "bogus",
                                                                             "render_mode", "width", ""]), VALUE)
                                                 .map(lambda kv: f"{kv[0]}={kv[1]}"), max_size=2),
                               "--format": st.sampled_from(["hdf5", "minari", "lerobot", "csv", ""])})
        if "--episodes" not in argv:
            argv += ["--episodes", "1"]
        return argv, out, []
    if which == "render":
        out = draw(path_kind(w, fresh, ".png"))
        argv = ["render", "--env", draw(st.sampled_from(["pick", "maze", "nope"])), "--out", out,
                "--width", draw(st.sampled_from(["32", "16", "0", "-1", "100000", "x"])),
                "--height", draw(st.sampled_from(["24", "16", "0", "-3", "100000"]))]
        argv += options(draw, {"--index": NUMBERS, "--split": st.sampled_from(["train", "test", "x"]),
                               "--overwrite": None})
        return argv, out, []
    if which == "eval":
        run_dir = draw(st.sampled_from([w["run"], w["run"], w["dir"], w["file"], fresh]))
        argv = ["eval", "--run", run_dir, "--json", "--device", "cpu",
                "--episodes", draw(st.sampled_from(["2", "1", "0", "-1", "101", "x", "nan"]))]
        argv += options(draw, {"--split": st.sampled_from(["test", "valid", "train", "x", ""])})
        return argv, None, [run_dir]
    if which == "relabel":
        out = draw(path_kind(w, fresh, ".h5", {"demos": w["demos"], "checkpoint": w["run"] / "checkpoint.pt",
                                               "config": w["run"] / "config.json", "maze": w["maze"]}))
        run_dir = draw(st.sampled_from([w["run"], w["run"], w["dir"], fresh]))
        demos = draw(st.sampled_from([w["demos"], w["demos"], w["maze"], w["dir"], fresh / "x.h5"]))
        argv = ["relabel", "--run", run_dir, "--demos", demos, "--out", out, "--device", "cpu"]
        argv += options(draw, {"--overwrite": None, "--json": None})
        return argv, out, [run_dir, demos]
    if which == "report":
        out = draw(path_kind(w, fresh, "", {"run": w["run"], "root": fresh}))
        src = draw(st.sampled_from([w["run"], w["run"], w["dir"], fresh / "none"]))
        argv = ["report", src, "--out", out, "--json"]
        argv += options(draw, {"--index": NUMBERS, "--snapshot-steps": st.sampled_from(["", "0", "-5", "x", "1,2"]),
                               "--width": NUMBERS, "--height": NUMBERS, "--overwrite": None})
        return argv, out, [src]
    if which == "bench_update":
        argv = ["bench", "update", "--repeats", draw(st.sampled_from(["1", "0", "-1"])), "--json"]
        argv += options(draw, {"--updates": st.sampled_from(["1", "2", "0", "-4", "x"]),
                               "--batch": st.sampled_from(["8", "0", "-1", "x"]),
                               "--hidden": st.sampled_from(["8", "8,8", "0", "-1,2", "", "x"]),
                               "--obs-dim": st.sampled_from(["4", "0", "-2"]), "--act-dim": st.sampled_from(["2", "0"]),
                               "--threads": st.sampled_from(["1", "0", "-1"]), "--no-bf16": None})
        return argv, None, []
    if which == "bench_env":
        argv = ["bench", "env", "--env", draw(st.sampled_from(["maze", "nope"])), "--json", "--no-reference",
                "--steps", draw(st.sampled_from(["5", "0", "-1", "x"])),
                "--repeats", draw(st.sampled_from(["1", "0", "-2"]))]
        return argv, None, []
    if which == "convert":
        to = draw(st.sampled_from(["minari", "hdf5", "lerobot", "csv"]))
        src = draw(st.sampled_from([w["maze"], w["maze"], w["demos"], w["dir"], fresh / "none.h5"]))
        out = draw(path_kind(w, fresh, "", {"src": src}))
        argv = ["dataset", "convert", src, "--to", to, "--out", out, "--json"]
        argv += options(draw, {"--id": st.sampled_from(["pear/maze/fuzz-v0", "bad id!!", "", "a/b", "x-v0", "../x-v0"])
                               | TEXT, "--overwrite": None})
        return argv, out, [src]
    if which == "info":
        src = draw(st.sampled_from([w["demos"], w["maze"], w["dir"], w["file"], fresh / "x.h5"]))
        argv = ["dataset", draw(st.sampled_from(["info", "validate"])), src]
        argv += options(draw, {"--json": None})
        return argv, None, [src]
    # sweep: at least one entry of the grid is bad, so nothing may train
    good_envs, good_algos = [ENV], ["pear-bc", "flat"]
    envs = draw(st.lists(st.sampled_from(["nope", "pick", ENV, ""]), min_size=1, max_size=2))
    algos = draw(st.lists(st.sampled_from(["pear-bc", "nope", "flat"]), min_size=1, max_size=2))
    seeds = draw(st.sampled_from(["0", "-1", "x", "0-1", "", "0,0"]))
    bad_set = draw(st.sampled_from([[], ["--set", "lr=-1"], ["--set", "batch_size=0"], ["--set", "bogus=1"]]))
    if envs == good_envs and set(algos) <= set(good_algos) and seeds in ("0", "0-1") and not bad_set:
        envs = ["nope"]
    argv = ["sweep", "--envs", ",".join(envs), "--algos", ",".join(algos), "--seeds", seeds, "--out", fresh / "sw",
            "--demos", w["demos"], "--json", "--workers", "1", *SMALL_SETS, *bad_set]
    return argv, None, [w["demos"]]


@pytest.mark.parametrize("which", COMMANDS)
@fuzz(8)
@given(data=st.data())
def test_options_of_every_command(world, capsys, which, data):
    argv, out, inputs = data.draw(command(world, which))
    case("options", options_case, argv, out, inputs, capsys)


def options_case(argv, out, inputs, capsys) -> None:
    before = digest(*inputs)
    code, _ = call(argv, capsys)
    assert digest(*inputs) == before, f"{argv} changed an input"
    if argv[0] == "sweep":
        made = Path(argv[argv.index("--out") + 1])
        assert code != 0 and not any(made.glob("*/config.json")), f"{argv}: a job trained before the grid was checked"
    if code == 0:
        check_output(argv, out)


# ------------------------------------------------------------------------------------------- suite files
def toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    return '"' + "".join("\\" + ch if ch in '"\\' else f"\\u{ord(ch):04x}" if ord(ch) < 0x20 or ord(ch) == 0x7F
                         else ch for ch in text) + '"'


def toml_value(value) -> str:
    """A value as TOML, inline (a table as ``{k = v}``), on one line."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else "inf" if value > 0 else "-inf"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, datetime.date):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(map(toml_value, value)) + "]"
    return "{" + ", ".join(f"{toml_string(k)} = {toml_value(v)}" for k, v in value.items()) + "}"


def toml_document(suite: dict) -> str:
    """A suite as a TOML file: its jobs as [[jobs]] tables where they are tables, the rest inline."""
    jobs = suite.get("jobs")
    headed = isinstance(jobs, list) and bool(jobs) and all(isinstance(j, dict) for j in jobs)
    lines = [f"{toml_string(k)} = {toml_value(v)}" for k, v in suite.items() if not (k == "jobs" and headed)]
    for job in jobs if headed else []:
        lines += ["", "[[jobs]]", *(f"{toml_string(k)} = {toml_value(v)}" for k, v in job.items())]
    return "\n".join(lines) + "\n"


#: any TOML value: what a key may be given by mistake
ANY_TOML = st.recursive(
    st.one_of(st.booleans(), st.integers(-2**63, 2**63 - 1), st.floats(), TEXT, st.dates()),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(TEXT, inner, max_size=3), max_leaves=6)


def mostly(good, odd, one_in: int = 16):
    """``good``; one time in ``one_in`` a value of ``odd`` or of any other type (the draws that hypothesis
    favours, the smallest, are the good ones)."""
    return st.integers(0, one_in - 1).flatmap(lambda i: (odd | ANY_TOML) if i == one_in - 1 else good)


def one_or_more(values):
    return values | st.lists(values, min_size=1, max_size=3, unique=True)


#: names of demo files: tables of the suite, envs, a maze file under a pick name, a file that is no HDF5
DEMO_NAMES = st.sampled_from(["pick_two", "maze_two", "maze", "pick", "rope-v0", "junk"])
ODD_NAMES = st.sampled_from(["nosuchdemos", "../up", "", "x y", "pear/Pick-v0"])
SUITE_JOB_KEYS = {
    "env": mostly(one_or_more(st.sampled_from(["pick", "maze", "bin"])),
                  one_or_more(st.sampled_from(["rope", "rope-v0", "pear/Pick-v0", "nope", "", ENV]))),
    "algo": mostly(one_or_more(st.sampled_from(["pear-bc", "pear-irl", "bc", "flat"])),
                   one_or_more(st.sampled_from(["hier", "nope", "", "pear-bc/x"]))),
    "seed": mostly(one_or_more(st.integers(0, 3)), st.sampled_from([-1, 2**32, True, "zero", 1.5, [0, "1"]])),
    "variant": mostly(st.sampled_from(["tiny", "a.b-c_d"]), ODD_NAMES),
    "demos": mostly(DEMO_NAMES, ODD_NAMES),
    "preset": mostly(st.sampled_from(["cpu", "paper"]), st.sampled_from(["x", ""])),
    "set": mostly(st.dictionaries(st.sampled_from(["steps", "eval_episodes", "batch_size", "psi", "relabel"]),
                                  st.sampled_from([50, 1, 0.005, "adaptive", "single"]), max_size=3),
                  st.dictionaries(st.sampled_from(["bogus", "", "a=b", "sac.lr", "hidden", "steps"]),
                                  st.sampled_from([-1, 1.5, "x", "none", True, [1, 2], float("nan")]), min_size=1,
                                  max_size=2)),
}
SUITE_DEMO_KEYS = {
    "env": mostly(st.sampled_from(["pick", "maze", "rope-v0", "pear/Maze-v0"]), st.sampled_from(["nope", ""])),
    "episodes": mostly(st.sampled_from([1, 2, 100]), st.sampled_from([0, 101, -1, "x", 1.5])),
    "seed": mostly(st.sampled_from([0, 3]), st.sampled_from([-1, 2**32, False])),
    "noisy_share": mostly(st.sampled_from([0, 0.0, 0.25, 1]), st.sampled_from([1.5, -0.1, float("nan")])),
    "noise_std": mostly(st.sampled_from([0.3, 0.1]), st.sampled_from([0, -1.0, float("inf")])),
    "set": mostly(st.fixed_dictionaries({}, optional={"goal_mode": st.just("fixed")}),
                  st.dictionaries(st.sampled_from(["obs_mode", "bogus"]), st.sampled_from(["state", 1]),
                                  min_size=1, max_size=2)),
}


@st.composite
def table(draw, keys: dict, needed: tuple[str, ...]) -> dict:
    """A table of some of ``keys`` (those ``needed`` nearly always), now and then an unknown key."""
    out = {k: draw(v) for k, v in keys.items() if draw(st.integers(0, 19)) < (19 if k in needed else 6)}
    if draw(st.integers(0, 19)) == 19:
        out[draw(TEXT)] = draw(ANY_TOML)
    return out


@st.composite
def suite_file(draw) -> bytes:
    """A suite file: mostly a TOML document of jobs and demo tables with odd values, now and then bytes."""
    if draw(st.integers(0, 29)) == 29:
        return draw(st.binary(max_size=20))
    suite: dict = {}
    if draw(st.booleans()):
        suite["description"] = draw(mostly(TEXT, st.nothing()))
    if draw(st.integers(0, 3)) == 3:
        suite["preset"] = draw(SUITE_JOB_KEYS["preset"])
    if draw(st.integers(0, 19)) < 19:
        suite["jobs"] = draw(mostly(st.lists(table(SUITE_JOB_KEYS, ("env", "algo", "seed")), min_size=1, max_size=2),
                                    st.just([])))
    if draw(st.integers(0, 3)) < 3:
        suite["demos"] = draw(mostly(st.dictionaries(DEMO_NAMES, table(SUITE_DEMO_KEYS, ("env",)), max_size=2),
                                     st.dictionaries(ODD_NAMES, table(SUITE_DEMO_KEYS, ("env",)), max_size=2)))
    if draw(st.integers(0, 19)) == 19:
        suite[draw(TEXT)] = draw(ANY_TOML)
    text = toml_document(suite)
    tomllib.loads(text)  # the generator writes TOML: a parse error here is the serialiser's, not the sweep's
    return text.encode()


@fuzz(60)
@given(text=suite_file())
def test_suite_files(world, capsys, text):
    case("suite files", suite_case, world, text, capsys)


def suite_case(w, text: bytes, capsys) -> None:
    """A valid plan (--list), then the same sweep past its --until (every job checked, none started), or one
    line at exit 2 or 3; never a run folder, a lock or a demo file."""
    fresh = scratch(w)
    data, out, path = fresh / "data", fresh / "runs", fresh / "suite.toml"
    data.mkdir()
    for name in ("maze", "pick_two"):
        shutil.copy2(w["maze"], data / f"{name}_demos.h5")
    (data / "junk_demos.h5").write_bytes(b"not a demo file\n" * 4)
    path.write_bytes(text)
    before = digest(data)
    argv = ["sweep", "--suite", path, "--out", out, "--data", data, "--json"]
    listed, plan = call([*argv, "--list"], capsys)
    checked, summary = call([*argv, "--until", "2000-01-01 00:00", "--workers", "1"], capsys)
    assert listed in (0, 2, 3) and checked in (0, 2, 3), (text, listed, checked)
    if listed == 0:
        rows = json.loads(plan)
        assert rows and all(Path(r["run_dir"]).parent == out.resolve() and r["command"][1:4] == ["-m", "pear_cli",
                                                                                               "train"] for r in rows)
        assert checked != 0 or json.loads(summary)["counts"]["not started"] == len(rows), text
    else:
        assert checked == listed, (text, listed, checked)
    assert not out.exists() and digest(data) == before and sorted(p.name for p in data.iterdir()) == [
        "junk_demos.h5", "maze_demos.h5", "pick_two_demos.h5"], text


# ------------------------------------------------------------------------------------- damaged demo files
ARRAYS = ("actions", "rewards", "dones", "successes", "states", "obs/observation", "obs/achieved_goal",
          "obs/desired_goal", "next_obs/observation", "next_obs/achieved_goal", "next_obs/desired_goal")
ODD = st.sampled_from([-1, 0, 10**9, 2**63 - 1, 1.5, float("nan"), "x", b"\xff\xfe", "", "demo_0", "[1, 2", "{}",
                       '{"env_name": "nope"}', '{"env_name": "maze", "env_kwargs": {"bogus": 1}}', "null"])


@st.composite
def damage(draw):
    """A list of damage operations on a demo file (applied in order)."""
    op = st.one_of(
        st.tuples(st.just("truncate"), st.floats(0.0, 0.999)),
        st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0.0, 0.9999), st.integers(0, 7)), min_size=1,
                                            max_size=8)),
        st.tuples(st.just("value"), st.integers(0, 9), st.sampled_from(ARRAYS), st.integers(0, 10**6),
                  st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e300, 7.0])),
        st.tuples(st.just("cut_dim"), st.sampled_from(ARRAYS), st.booleans()),
        st.tuples(st.just("rows"), st.integers(0, 9), st.sampled_from(ARRAYS), st.sampled_from([-1, 1, -10**6])),
        st.tuples(st.just("attr"), st.sampled_from(["/", "data", "data/demo_0", "data/demo_3"]),
                  st.sampled_from(["num_samples", "split", "config_index", "seed", "success", "committed", "total",
                                   "num_demos", "attempts", "env_args", "complete", "pear_format_version"]),
                  st.one_of(ODD, st.just(None))),
        st.tuples(st.just("delete"), st.sampled_from(["data", "mask", "mask/train", "data/demo_2",
                                                      *(f"data/demo_1/{a}" for a in ARRAYS)])),
        st.tuples(st.just("dtype"), st.sampled_from(ARRAYS), st.sampled_from(["S8", "int8", "float16", "bool"])),
        st.tuples(st.just("duplicate"), st.integers(1, 9)),
        st.tuples(st.just("foreign"), st.sampled_from(["empty_h5", "junk", "empty", "folder", "other_h5"])),
    )
    return draw(st.lists(op, min_size=1, max_size=3))


def apply_damage(path: Path, ops: list) -> None:
    for op in ops:
        kind = op[0]
        if not path.is_file() and kind != "foreign":
            return
        if kind == "truncate":
            data = path.read_bytes()
            path.write_bytes(data[: int(len(data) * op[1])])
        elif kind == "flip":
            data = bytearray(path.read_bytes())
            for frac, bit in op[1] if data else []:
                data[int(len(data) * frac)] ^= 1 << bit
            path.write_bytes(bytes(data))
        elif kind == "foreign":
            if path.is_dir():
                continue
            path.unlink()
            if op[1] == "empty_h5":
                h5py.File(path, "w").close()
            elif op[1] == "other_h5":
                with h5py.File(path, "w") as f:
                    f.create_group("data").create_dataset("demo_0", data=np.arange(4))
                    f["data"].attrs["env_args"] = "{}"
            elif op[1] == "junk":
                path.write_bytes(bytes(range(256)) * 8)
            elif op[1] == "empty":
                path.write_bytes(b"")
            else:
                path.mkdir()
        else:
            try:
                _edit_h5(path, op)
            except (OSError, KeyError, ValueError, TypeError, RuntimeError):
                pass  # the damage itself could not be done on this file: leave it as it is


def _edit_h5(path: Path, op: tuple) -> None:
    with h5py.File(path, "r+") as f:
        kind = op[0]
        demos = sorted((n for n in f["data"] if n.startswith("demo_")), key=lambda n: int(n.split("_")[1]))
        if kind == "value":
            ds = f["data"][demos[op[1] % len(demos)]][op[2]]
            a = ds[()]
            if a.size:
                flat = a.reshape(-1).astype(np.float64)
                flat[op[3] % flat.size] = op[4]
                ds[...] = flat.reshape(a.shape).astype(a.dtype) if a.dtype.kind == "f" else \
                    np.clip(np.nan_to_num(flat), 0, 255).reshape(a.shape).astype(a.dtype)
        elif kind in ("cut_dim", "rows", "dtype"):
            targets = demos if kind == "cut_dim" and op[2] else [demos[(op[1] if kind == "rows" else 0) % len(demos)]]
            key = op[2] if kind == "rows" else op[1]
            for name in targets:
                g = f["data"][name]
                a = g[key][()]
                if kind == "cut_dim":
                    b = a[:, :-1] if a.ndim == 2 else a[:-1]
                elif kind == "rows":
                    b = np.concatenate([a, a[-1:]]) if op[3] == 1 else a[:op[3]] if op[3] == -1 else a[:0]
                else:
                    b = a.astype(op[2]) if op[2] != "S8" else a.astype("S8")
                del g[key]
                g.create_dataset(key, data=b)
        elif kind == "attr":
            obj = f[op[1]] if op[1] != "/" else f
            if op[3] is None:
                obj.attrs.pop(op[2], None)
            else:
                obj.attrs[op[2]] = op[3]
        elif kind == "delete":
            if op[1] in f:
                del f[op[1]]
        elif kind == "duplicate":  # demo i becomes a copy of demo 0: valid data, the same configuration twice
            name = demos[op[1] % len(demos)]
            if name != demos[0]:
                del f["data"][name]
                f.copy(f["data"][demos[0]], f["data"], name=name)


DEMO_COMMANDS = ("validate", "info", "train", "relabel", "convert", "collect")


@pytest.mark.parametrize("which", DEMO_COMMANDS)
@fuzz(10)
@given(data=st.data())
def test_damaged_demo_files(world, capsys, which, data):
    w = world
    fresh = scratch(w)
    maze = which == "collect" or data.draw(st.booleans())
    path = fresh / ("maze.h5" if maze else "pm.h5")
    shutil.copy2(w["maze"] if maze else w["demos"], path)
    ops = data.draw(damage())
    apply_damage(path, ops)
    commands = {"validate": ["dataset", "validate", path], "info": ["dataset", "info", path, "--json"],
                "train": ["train", "--algo", data.draw(st.sampled_from(["pear-bc", "pear-irl"])), "--env",
                          "maze" if maze else ENV, "--demos", path, "--out", fresh / "run", "--json", *SMALL_SETS],
                "relabel": ["relabel", "--run", w["run"], "--demos", path, "--out", fresh / "dg.h5", "--device", "cpu"],
                "convert": ["dataset", "convert", path, "--to", "minari", "--out", fresh / "minari", "--id",
                            "pear/x/fuzz-v0"],
                "collect": ["collect", "--env", "maze", "--episodes", "3", "--max-attempts", "3", "--resume", "--out",
                            path, "--json"]}
    argv = commands[which]
    case("demo files", demo_case, w, argv, path, ops, maze, fresh, capsys)


def demo_case(w, argv, path, ops, maze, fresh, capsys) -> None:
    before = digest(path, w["run"], w["demos"])
    code, _ = call(argv, capsys)
    if argv[0] == "collect" and code == 0:
        from pear.data.hdf5 import validate
        assert validate(path).ok
    else:
        assert digest(path, w["run"], w["demos"]) == before, f"{argv} ({ops}) changed an input"
    if argv[0] == "dataset" and argv[1] == "validate" and code == 0:  # what validate passes, training reads
        code, _ = call(["train", "--algo", "pear-bc", "--env", "maze" if maze else ENV, "--demos", path, "--out",
                        fresh / "run2", "--json", *SMALL_SETS], capsys)
        assert code in (0, 2), f"validate passed {ops}, train then exited {code}"


# -------------------------------------------------------------------------------------- damaged run folders
RUN_FILES = ("config.json", "metrics.jsonl", "checkpoint.pt", "env.json", "provenance.json")
JSON_ODD = st.sampled_from(["NaN", "Infinity", "-1", "0", "1e309", "\"x\"", "null", "[]", "{}", "true", "2.5",
                            "-1e9", "100000000000"])


@st.composite
def run_damage(draw):
    target = draw(st.sampled_from(RUN_FILES))
    kind = draw(st.sampled_from(["cut", "flip", "binary", "delete", "empty", "value", "row"]))
    return target, kind, draw(st.floats(0.0, 0.999)), draw(st.integers(0, 10**6)), draw(JSON_ODD)


def apply_run_damage(run_dir: Path, target: str, kind: str, frac: float, pick: int, odd: str) -> None:
    path = run_dir / target
    if kind == "cut":
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * frac)])
    elif kind == "flip":
        data = bytearray(path.read_bytes())
        if data:
            data[int(len(data) * frac)] ^= 1 << (pick % 8)
        path.write_bytes(bytes(data))
    elif kind == "binary":
        path.write_bytes(bytes((i * 37 + pick) % 256 for i in range(512)))
    elif kind == "delete":
        path.unlink()
    elif kind == "empty":
        path.write_bytes(b"")
    elif target == "config.json":  # one field, nested or flat, gets an odd JSON value
        cfg = json.loads(path.read_text())
        names = [(g, a) for g, a in FIELDS.values()]
        group, attr = names[pick % len(names)]
        holder = cfg[group] if group else cfg
        holder[attr] = json.loads(odd) if odd not in ("NaN", "Infinity") else float(odd.replace("Infinity", "inf"))
        path.write_text(json.dumps(cfg))
    elif target == "metrics.jsonl":
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        key = ("test_success", "env_steps", "nonstationarity", "train_success", "step", "final")[pick % 6]
        row = rows[pick % len(rows)]
        if kind == "row":
            rows.insert(pick % (len(rows) + 1), json.loads(odd) if odd not in ("NaN", "Infinity") else float("nan"))
        else:
            row[key] = float("nan") if odd == "NaN" else float("inf") if odd == "Infinity" else json.loads(odd)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    else:  # value/row on another file: a JSON value where a file was
        path.write_text(odd)


@pytest.mark.parametrize("which", ("eval", "relabel", "report", "train"))
@fuzz(12)
@given(data=st.data())
def test_damaged_run_folders(world, capsys, which, data):
    w = world
    fresh = scratch(w)
    run_dir = fresh / "run"
    shutil.copytree(w["run"], run_dir)
    damage_ = data.draw(run_damage())
    apply_run_damage(run_dir, *damage_)
    argv = {"eval": ["eval", "--run", run_dir, "--episodes", "2", "--json", "--device", "cpu"],
            "relabel": ["relabel", "--run", run_dir, "--demos", w["demos"], "--out", fresh / "dg.h5", "--device",
                        "cpu"],
            "report": ["report", run_dir, "--out", fresh / "report", "--json"],
            "train": ["train", "--algo", "pear-bc", "--env", ENV, "--demos", w["demos"], "--out", run_dir, "--json",
                      "--resume", *SMALL_SETS]}[which]
    case("run folders", run_case, w, argv, run_dir, damage_, fresh, capsys)


def run_case(w, argv, run_dir, damage_, fresh, capsys) -> None:
    inputs = [w["demos"]] + ([run_dir] if argv[0] != "train" else [])
    before = digest(*inputs)
    code, _ = call(argv, capsys)
    assert digest(*inputs) == before, f"{argv} ({damage_}) changed an input"
    if argv[0] == "report" and code == 0:
        for row in json.loads((fresh / "report" / "summary.json").read_text())["rows"]:
            # the IQM only from three seeds (a one-run report has none)
            numbers = [row[k] for k in ("mean", "min", "max", "iqm") if row[k] is not None]
            assert len(numbers) >= 3 and all(np.isfinite(v) and 0 <= v <= 1 for v in numbers), damage_
