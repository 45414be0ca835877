"""`pear collect` end to end on the maze: replay exactness, kill -9 safety, resume without gaps."""

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import pear.envs
from pear.data.hdf5 import OBS_KEYS, describe, read_demos, read_env_args, validate
from pear.errors import UsageError
from pear.workflows.collect import collect
from pear_cli.app import run


@pytest.fixture(scope="module")
def maze_demos(tmp_path_factory):
    path = tmp_path_factory.mktemp("demos") / "maze.h5"
    result = collect("maze", 4, path, seed=3)
    assert result.kept == 4
    return path


@pytest.mark.parametrize("name", sorted(pear.envs.REGISTRY))
def test_replaying_actions_from_the_stored_configuration_reproduces_states(name, tmp_path):
    path = tmp_path / f"{name}.h5"
    collect(name, 1, path, seed=5, keep_failed=True, max_attempts=1)
    env = pear.envs.make(name)
    (ep,) = read_demos(path)
    obs, _ = env.reset(seed=ep.seed, options={"split": ep.split, "index": ep.config_index})
    for t in range(len(ep)):
        np.testing.assert_array_equal(env.get_state(), ep.states[t])
        for k in OBS_KEYS:
            np.testing.assert_array_equal(obs[k], ep.obs[k][t])
        obs, reward, _, _, info = env.step(ep.actions[t])
        np.testing.assert_array_equal(obs["observation"], ep.next_obs["observation"][t])
        assert reward == ep.rewards[t] and info["is_success"] == bool(ep.successes[t])
    assert info["is_success"] == ep.success


def test_setting_a_stored_state_continues_the_demo(maze_demos):
    env = pear.envs.make("maze")
    ep = read_demos(maze_demos)[1]
    env.reset(options={"split": ep.split, "index": ep.config_index})
    t = len(ep) // 2
    env.set_state(ep.states[t])
    obs, *_ = env.step(ep.actions[t])
    np.testing.assert_array_equal(obs["observation"], ep.next_obs["observation"][t])


def _collect_cmd(out, n, *extra, env="maze"):
    return [sys.executable, "-m", "pear_cli", "collect", "--env", env, "--episodes", str(n), "--seed", "7",
            "--out", str(out), "--json", *extra]


def test_kill_9_keeps_completed_episodes_and_resume_fills_without_gaps(tmp_path):
    n = 10
    ref, killed = tmp_path / "ref.h5", tmp_path / "killed.h5"
    subprocess.run(_collect_cmd(ref, n), check=True, capture_output=True)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    rng = np.random.default_rng(0)
    seen = []
    for delay in sorted(rng.uniform(1.5, 4.0, size=3)):
        proc = subprocess.Popen(_collect_cmd(killed, n, "--resume"), env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if killed.exists():
            report = validate(killed)
            assert report.ok, report.errors
            seen.append(report.info.episodes)
            assert run(["dataset", "validate", str(killed)]) == 0
    assert seen and seen == sorted(seen)
    subprocess.run(_collect_cmd(killed, n, "--resume"), check=True, capture_output=True)
    a, b = read_demos(ref), read_demos(killed)
    assert len(a) == len(b) == n
    for x, y in zip(a, b):
        assert (x.config_index, x.seed) == (y.config_index, y.seed)
        np.testing.assert_array_equal(x.actions, y.actions)
        np.testing.assert_array_equal(x.states, y.states)
    assert validate(killed).info.complete


@pytest.mark.parametrize("delay", [1.5, 2.5])
def test_sigterm_is_an_interruption_with_exit_130(tmp_path, delay):
    """A SIGTERM while the command still imports (a signal inside an import can surface as an ImportError
    or a bare exit code) or while it collects ends the same way: exit 130, one line on stderr."""
    out = tmp_path / "t.h5"
    # the kitchen's 100 episodes take far longer than the delay (the maze's 50 ended within it on a fast CPU)
    proc = subprocess.Popen(_collect_cmd(out, 100, env="kitchen"), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(delay)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130
    assert err.strip().splitlines()[-1].startswith("error: interrupted")
    assert not out.exists() or validate(out).ok  # before the first episode there is no file yet


def test_cli_collect_json_and_refuses_to_clobber(tmp_path, capsys):
    out = tmp_path / "c.h5"
    assert run(["collect", "--env", "maze", "--episodes", "2", "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["kept"] == 2 and d["expert_success_rate"] == 1.0
    assert run(["collect", "--env", "maze", "--episodes", "2", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


def test_noisy_share_makes_sub_optimal_demos_reproducibly(tmp_path):
    """--noisy-share / --noise-std: that share of the attempts acts with noisy expert actions (recorded as
    executed); the same seed draws the same ones; the file's env_args say so, each demo's `noisy` flag and
    `dataset info` tell which were kept; share 0 is the plain expert."""
    clean = collect("pick", 4, tmp_path / "clean.h5", seed=3)
    noisy = collect("pick", 4, tmp_path / "noisy.h5", seed=3, noisy_share=1.0, noise_std=0.1)
    again = collect("pick", 4, tmp_path / "again.h5", seed=3, noisy_share=1.0, noise_std=0.1)
    a, b, c = (read_demos(r.path) for r in (clean, noisy, again))
    same_config = [(x, y) for x in a for y in b if x.config_index == y.config_index]
    assert same_config and all(not np.allclose(x.actions[: len(y)], y.actions[: len(x)]) for x, y in same_config)
    assert all(np.array_equal(y.actions, z.actions) for y, z in zip(b, c))
    assert read_env_args(noisy.path)["noisy_share"] == 1.0 and "noisy_share" not in read_env_args(clean.path)
    assert all(y.noisy for y in b) and not any(x.noisy for x in a)
    assert describe(noisy.path)["noisy"] == 4 and describe(clean.path)["noisy"] == 0
    with h5py.File(noisy.path, "r+") as f:  # a noisy file from before demos carried the flag: not 0, unknown
        for g in f["data"].values():
            del g.attrs["noisy"]
    old = describe(noisy.path)
    assert old["noisy"] is None and any("noisy" in n for n in old["notes"])
    with pytest.raises(UsageError, match="both or neither"):
        collect("pick", 2, tmp_path / "bad.h5", noisy_share=0.5)
