"""`pear sweep --suite`: a suite file's jobs run through the local launcher (and a real local Ray cluster in
test_sweep_ray.py), its demo file collected once by the first job, finished runs gathered with --harvest
and skipped on a fresh machine, --until respected, and a bad suite file refused with one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from pear.envs import resolve
from test_sweep import ENV

TINY = """
description = "two smoke-size PEAR-BC runs on pick"

[[jobs]]
seed = [0, 1]
env = "pick"
algo = "pear-bc"
variant = "tiny"
demos = "pick_two"
set = { steps = 50, eval_episodes = 1, eval_train_episodes = 1, final_eval_episodes = 1, final_eval_train_episodes = 1, updates_per_episode = 2, batch_size = 32 }

[demos.pick_two]
env = "pick"
episodes = 2
"""
NAMES = ["pear-bc-pick-tiny-s0", "pear-bc-pick-tiny-s1"]


def sweep(*args: str, cwd: Path, check: bool = True, env: dict[str, str] = ENV) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "pear_cli", "sweep", *args], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.fixture()
def suite(tmp_path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.mark.slow
def test_a_suite_runs_collects_its_demos_once_and_is_gathered(suite, tmp_path):
    listed = json.loads(sweep("--suite", str(suite), "--list", "--json", cwd=tmp_path).stdout)
    assert [j["name"] for j in listed] == NAMES and "--set" in listed[0]["command"]
    done = json.loads(sweep("--suite", str(suite), "--workers", "2", "--threads", "1", "--harvest", "results",
                            "--json", cwd=tmp_path).stdout)
    assert done["counts"]["ran"] == 2 and done["out"] == "runs/tiny"
    assert (tmp_path / "data" / "pick_two_demos.h5").is_file()
    collects = sum((tmp_path / "runs" / "tiny" / n / "sweep.log").read_text().count(" collect ") for n in NAMES)
    assert collects == 1  # the first job made it, the other found it
    for name in NAMES:
        gathered = tmp_path / "results" / name
        assert {p.name for p in gathered.iterdir()} >= {"config.json", "metrics.jsonl", "provenance.json", "env.json"}
        cfg = json.loads((gathered / "config.json").read_text())
        assert cfg["threads"] == 1 and cfg["steps"] == 50
    again = json.loads(sweep("--suite", str(suite), "--json", cwd=tmp_path).stdout)
    assert again["counts"]["skipped"] == 2  # their folders hold sweep_done.json
    # a fresh machine: the run folders are gone, the gathered runs are in git
    fresh = json.loads(sweep("--suite", str(suite), "--out", "elsewhere", "--harvest", "results", "--json",
                             cwd=tmp_path).stdout)
    assert fresh["counts"]["harvested"] == 2 and not (tmp_path / "elsewhere").exists()


def test_a_deadline_that_has_passed_starts_nothing(suite, tmp_path):
    past = json.loads(sweep("--suite", str(suite), "--until", "2000-01-01 00:00", "--json", cwd=tmp_path).stdout)
    assert past["counts"]["not started"] == 2 and not (tmp_path / "runs").exists()
    bad = sweep("--suite", str(suite), "--until", "soon", cwd=tmp_path, check=False)
    assert bad.returncode == 2 and "--until takes a time" in bad.stderr


@pytest.mark.parametrize("text, message", [
    ("[[jobs]]\nenv = 'pick'\nalgo = 'bc'\n", "needs env, algo and seed"),
    ("jobz = 1\n", "unknown key(s) jobz"),
    ("[[jobs]]\nenv = 'pick'\nalgo = 'bc'\nseed = 0\nsett = {a = 1}\n", "unknown key(s) sett"),
    ("[[jobs]\n", "not a suite (TOML"),
    ("[[jobs]]\nenv = 'pick'\nalgo = 'nope'\nseed = 0\n", "unknown algo"),
    ("[[jobs]]\nenv = 'pick'\nalgo = 'bc'\nseed = [0, 0]\n", "names two jobs alike"),
])
def test_a_bad_suite_is_one_line(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    proc = sweep("--suite", str(path), cwd=tmp_path, check=False)
    assert proc.returncode in (2, 3) and message in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


JOB = "[[jobs]]\nenv = 'pick'\nalgo = 'pear-bc'\nseed = {seed}\n{extra}"
#: the registry's id of each env these tests name (versions change: a test never writes one down)
ID = {name: resolve(name).env_id for name in ("pick", "maze", "rope", "rope-v0")}


@pytest.mark.parametrize("text, message", [
    (JOB.format(seed=0, extra="demos = 'nosuchdemos'\n"),
     'number 1: demos "nosuchdemos" is neither a [demos.nosuchdemos] table nor an env'),
    (JOB.format(seed=0, extra="demos = 'maze_two'\n[demos.maze_two]\nenv = 'maze'\nepisodes = 2\n"),
     f'number 1: demos "maze_two" are demos of {ID["maze"]} ([demos.maze_two] collects env maze), but env pick is '
     f'{ID["pick"]}'),
    (JOB.format(seed="'zero'", extra=""), 'number 1: seed "zero" is not an integer or a list of integers'),
    (JOB.format(seed="true", extra=""), "number 1: seed true is not an integer"),
    (JOB.format(seed=0, extra="") + JOB.format(seed=1, extra="set = 'steps=50'\n"),
     'number 2: set "steps=50" is not a table'),
    (JOB.format(seed=0, extra="variant = '../up'\n"), 'number 1: variant "../up" is not a name'),
    ("[[jobs]]\nenv = ['rope', 'rope-v0']\nalgo = 'pear-bc'\nseed = 0\ndemos = 'rope_ten'\n"
     "[demos.rope_ten]\nenv = 'rope-v0'\nepisodes = 10\n", f"but env rope is {ID['rope']}"),
    ("[[jobs]]\nenv = 'rope'\nalgo = 'pear-bc'\nseed = 0\ndemos = 'rope-v0'\n",
     f"demos of {ID['rope-v0']} (the standard collection of env rope-v0), but env rope is {ID['rope']}"),
    (JOB.format(seed=0, extra="demos = 'noisy'\n[demos.noisy]\nenv = 'pick'\nnoise_std = 0.3\n"),
     "[demos.noisy]: noise_std needs noisy_share"),
])
def test_a_job_is_refused_before_it_reads_what_it_cannot_use(tmp_path, text, message):
    """A job's every key is checked before any job starts: one line, exit 2, and nothing made (no run folder,
    no lock, no demo file: no collection started)."""
    (tmp_path / "suites").mkdir()
    (tmp_path / "suites" / "x.toml").write_text(text)
    proc = sweep("--suite", "suites/x.toml", cwd=tmp_path, check=False)
    assert proc.returncode == 2 and proc.stderr.startswith("error: suites/x.toml: "), proc.stderr
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == ["suites", "suites/x.toml"]


def test_an_existing_demo_file_of_another_env_is_refused_before_any_job(tmp_path):
    """Only the env the file records is read: a file of the maze under a pick job's demo name is refused."""
    (tmp_path / "x.toml").write_text(JOB.format(seed=0, extra="demos = 'pick_two'\n[demos.pick_two]\nenv = 'pick'\n"))
    (tmp_path / "data").mkdir()
    with h5py.File(tmp_path / "data" / "pick_two_demos.h5", "w") as f:
        f.create_group("data").attrs["env_args"] = json.dumps({"env_name": "maze", "env_id": ID["maze"]})
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    for extra in (["--list"], []):
        proc = sweep("--suite", "x.toml", *extra, cwd=tmp_path, check=False)
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert proc.stderr.startswith('error: x.toml: [[jobs]] number 1: demos "pick_two": ') and \
            f"holds demos of {ID['maze']}, but env pick is {ID['pick']}" in proc.stderr, proc.stderr
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    assert not (tmp_path / "runs").exists()


def test_a_gathered_run_of_another_version_of_the_env_is_refused_not_skipped(tmp_path):
    """A short name that has moved to a newer version since its run was gathered (rope was pear/Rope-v1)."""
    (tmp_path / "s.toml").write_text('description = "x"\n[[jobs]]\nseed = 0\nenv = "rope"\nalgo = "flat"\n')
    gathered = tmp_path / "results" / "flat-rope-s0"
    gathered.mkdir(parents=True)
    (gathered / "config.json").write_text(json.dumps({"algo": "flat", "env": "rope", "seed": 0}))
    (gathered / "env.json").write_text(json.dumps({"env": "rope", "env_id": "pear/Rope-v1", "env_kwargs": {}}))
    (gathered / "metrics.jsonl").write_text(json.dumps({"step": 0, "test_success": 0.5, "final": True}) + "\n")
    proc = sweep("--suite", "s.toml", "--out", "runs", "--harvest", "results", cwd=tmp_path, check=False)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1, proc.stderr[-2000:]
    assert "pear/Rope-v1" in err[0] and "pear/Rope-v2" in err[0] and 'env = "rope-v1"' in err[0]
    assert not (tmp_path / "runs").exists()
