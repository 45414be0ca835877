"""CLI surface: help, version, env table, one-line errors with documented exit codes."""

import json
import subprocess
import sys

import pytest

import pear
import pear.envs
from pear_cli.app import run


def test_version_and_help(capsys):
    assert run(["--version"]) == 0
    assert pear.__version__ in capsys.readouterr().out
    assert run(["--help"]) == 0
    out = capsys.readouterr().out
    for cmd in ("envs", "collect", "dataset", "bench", "render"):
        assert cmd in out


def test_help_texts_keep_their_bracketed_notes():
    """Rich reads "[default: ...]" in a help string as markup and drops it: every option's note must be
    escaped ("\\[default: ...]") so that `--help` shows it."""
    import click
    import typer

    from pear_cli.app import app

    def walk(cmd: click.Command):
        yield cmd
        for sub in getattr(cmd, "commands", {}).values():
            yield from walk(sub)

    raw = [f"{cmd.name} {p.name}" for cmd in walk(typer.main.get_command(app)) for p in cmd.params
           if "[" in (getattr(p, "help", None) or "").replace("\\[", "")]
    assert not raw


def test_envs_json_lists_every_registered_env(capsys):
    assert run(["envs", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in rows} == set(pear.envs.REGISTRY)
    maze = next(r for r in rows if r["name"] == "maze")
    assert maze["observation_shape"] == [113] and maze["goal_shape"] == [3]
    assert next(r for r in rows if r["name"] == "maze-v0")["observation_shape"] == [124]
    assert (maze["delta"], maze["c"], maze["horizon"]) == (0.05, 15, 225)
    noise = {r["name"]: r["demo_noise"] for r in rows}  # the default collection's noise, which collect --help names
    assert noise["kitchen"] == 0.05 and noise["maze"] == noise["kitchen-v0"] == 0.0


@pytest.mark.parametrize("argv, code", [
    (["collect", "--env", "nope", "--episodes", "1"], 2),
    (["collect", "--env", "maze", "--episodes", "0"], 2),
    (["collect", "--env", "maze", "--episodes", "many"], 2),
    (["collect", "--env", "maze", "--split", "holdout", "--episodes", "1", "--out", "/tmp/pear_never.h5"], 2),
    (["collect"], 2),
    (["bench", "env", "--env", "nope"], 2),
    (["dataset", "info", "/does/not/exist.h5"], 2),
])
def test_bad_input_gives_one_line_and_exit_code(argv, code, capsys):
    assert run(argv) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_console_script_exit_code_without_traceback():
    proc = subprocess.run([sys.executable, "-m", "pear_cli", "collect", "--env", "nope"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "error: unknown env 'nope'; choose one of: " + ", ".join(pear.envs.REGISTRY)


def test_bench_env_reports_ratio_against_raw_physics(capsys):
    # the median of three: one short timing on a busy machine can be off by a factor of two
    assert run(["bench", "env", "--env", "maze", "--steps", "100", "--repeats", "3", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_substeps"] == 20 and d["bound_env_steps_per_s"] == pytest.approx(d["mj_steps_per_s"] / 20)
    assert 0.2 < d["ratio_to_bound"] < 1.5


def test_bench_env_skips_a_reference_that_does_not_run_with_one_line(capsys, monkeypatch):
    """gymnasium-robotics' Fetch env fails on MuJoCo >= 3.12: the benchmark goes on and says why."""
    import pear.envs.bench as bench

    make = bench.gym.make

    def broken(env_id, *args, **kwargs):
        if str(env_id).startswith("Fetch"):
            raise AssertionError
        return make(env_id, *args, **kwargs)

    monkeypatch.setattr(bench.gym, "make", broken)
    assert run(["bench", "env", "--env", "pick", "--steps", "20", "--repeats", "1", "--json"]) == 0
    captured = capsys.readouterr()
    d = json.loads(captured.out)
    assert "reference_id" not in d and d["reference_skipped"].startswith("FetchPickAndPlace-v4 does not run with mujoco")
    assert captured.err.strip().startswith("reference skipped: FetchPickAndPlace-v4") and len(captured.err.strip().splitlines()) == 1
