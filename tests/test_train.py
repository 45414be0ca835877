"""End-to-end training on the numpy point mass: every algorithm runs, CLI save/load, determinism, resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from pear.data.hdf5 import describe
from pear.errors import UsageError
from pear.learn.agents import Level, _Rollout
from pear.learn.algos import ALGOS
from pear.learn.buffers import mix
from pear.learn.presets import resolve
from pear.learn.regularizers import BCTerm, GAILTerm, MarginTerm
from pear.learn.run_folder import CHECKPOINT, METRICS, PROVENANCE
from pear.learn.trainer import Trainer
from pear_cli.app import run as cli

from pointmass import ENV, strip_timing, write_demos
from smoke import SMOKE, as_sets

SMALL = SMOKE


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    return write_demos(tmp_path_factory.mktemp("demos") / "pm.h5", 10)


def _cfg(algo: str, demos: Path, **over):
    needs_demos = ALGOS[algo].values.get("il", "irl") != "none" or ALGOS[algo].values.get("relabel", "adaptive") != "none"
    return resolve(algo, ENV, "cpu", {**SMALL, "demos": str(demos) if needs_demos else "", **over})


@pytest.mark.parametrize("algo", [
    pytest.param(a, marks=pytest.mark.skip(reason="primitives need a MuJoCo env: tests/test_primitives.py trains raps"))
    if ALGOS[a].values.get("primitives") else a for a in sorted(ALGOS)])
def test_every_algorithm_trains(algo, demos, tmp_path):
    rows = Trainer(_cfg(algo, demos), tmp_path / algo).run()
    assert [r["step"] for r in rows] == [0, 150, 300]
    assert rows[-1]["final"] and all(0.0 <= r["test_success"] <= 1.0 for r in rows)
    loss_keys = [k for k in rows[-1] if k.endswith("/loss_q") or k.endswith("/bc") or k.endswith("/disc")]
    assert loss_keys and all(np.isfinite(rows[-1][k]) for k in loss_keys)
    assert (tmp_path / algo / CHECKPOINT).exists()


def test_dac_critic_reward_comes_from_the_discriminator(demos, tmp_path):
    """dac: the critic's batch reward is the discriminator's (finite, in [-1, 0]), not the env's."""
    trainer = Trainer(_cfg("dac", demos), tmp_path / "dac")
    rows = trainer.run()
    assert np.isfinite(rows[-1]["flat/disc"]) and "flat/gen" not in rows[-1]
    level = trainer.agent.level
    disc_batch = level.batch(np.random.default_rng(3))
    level.reward_term = None  # the same rows with the env's reward
    env_batch = level.batch(np.random.default_rng(3))
    assert torch.equal(disc_batch["x"], env_batch["x"]) and torch.equal(disc_batch["a"], env_batch["a"])
    r = disc_batch["r"]
    assert torch.isfinite(r).all() and (r >= -1).all() and (r <= 0).all()
    assert not torch.allclose(r, env_batch["r"])


def test_il_high_sets_the_high_levels_term_only(demos, tmp_path):
    """il_high=bc with il=irl: BC at the high level, GAIL at the low level (to tell the levels apart)."""
    trainer = Trainer(_cfg("pear-irl", demos, il_high="bc"), tmp_path / "mixed")
    kinds = lambda level: {type(t) for t in level.terms} - {MarginTerm}
    assert kinds(trainer.agent.high) == {BCTerm} and kinds(trainer.agent.low) == {GAILTerm}
    rows = trainer.run()
    assert np.isfinite(rows[-1]["high/bc"]) and np.isfinite(rows[-1]["low/disc"])


def test_psi_high_weights_the_high_levels_term_only(demos, tmp_path):
    trainer = Trainer(_cfg("pear-bc", demos, psi_high=0.7), tmp_path / "psi")
    weight = lambda level: next(t.psi for t in level.terms if isinstance(t, BCTerm))
    assert weight(trainer.agent.high) == 0.7 and weight(trainer.agent.low) == trainer.cfg.imitation.psi != 0.7
    plain = Trainer(_cfg("pear-bc", demos), tmp_path / "plain")
    assert weight(plain.agent.high) == weight(plain.agent.low) == plain.cfg.imitation.psi


def test_gan_beta1_reaches_the_gail_levels_actor_and_discriminator_only(demos, tmp_path):
    trainer = Trainer(_cfg("pear-irl", demos, il_high="bc", gan_beta1=0.5), tmp_path / "b")
    beta1 = lambda opt: opt.param_groups[0]["betas"][0]
    high, low = trainer.agent.high, trainer.agent.low
    assert beta1(high.sac.optimizer) == 0.9 and beta1(low.sac.optimizer) == 0.5
    assert beta1(next(t for t in low.terms if isinstance(t, GAILTerm)).optimizer) == 0.5


@pytest.mark.parametrize("source", ["all", "demos"])
def test_norm_inputs_demos_keeps_the_demo_statistics(source, demos, tmp_path):
    """norm_inputs=demos: the normalisers hold the demos' statistics only, unchanged by online episodes."""
    trainer = Trainer(_cfg("pear-irl", demos, norm_inputs=source), tmp_path / source)
    before = [lv.norm.count.item() for lv in trainer.agent.levels]
    trainer.run()
    after = [lv.norm.count.item() for lv in trainer.agent.levels]
    assert (after == before) == (source == "demos") and min(before) > 0


def test_same_seed_same_metrics_other_seed_differs(demos, tmp_path):
    a = Trainer(_cfg("pear-irl", demos), tmp_path / "a").run()
    b = Trainer(_cfg("pear-irl", demos), tmp_path / "b").run()
    c = Trainer(_cfg("pear-irl", demos, seed=1), tmp_path / "c").run()
    assert strip_timing(a) == strip_timing(b)
    assert strip_timing(a) != strip_timing(c)


class _Kill(Exception):
    pass


def _cut(cfg, out: Path) -> None:
    """Run ``cfg`` into ``out`` and die in the middle of the episodes after the second checkpoint."""
    def killer(step, row):
        if row is None and step > 200:
            raise _Kill
    with pytest.raises(_Kill):
        Trainer(cfg, out).run(killer)


@pytest.mark.parametrize("algo,over", [("pear-bc", {}), ("pear-irl", {"relabel": "adaptive"}),
                                       ("pear-irl", {"actor_avg": 0.05})])
def test_resume_after_interruption_equals_uninterrupted(algo, over, demos, tmp_path):
    cfg = _cfg(algo, demos, steps=450, **over)
    full = Trainer(cfg, tmp_path / "full").run()

    _cut(cfg, tmp_path / "cut")
    state = torch.load(tmp_path / "cut" / CHECKPOINT, weights_only=False)
    # cut while the second row's evaluation ran in its child: resume evaluates it again
    assert len(state["metrics"]) == 2 and state["counters"]["pending_eval"]
    t = Trainer(cfg, tmp_path / "cut")
    assert t.resume()
    assert strip_timing(t.run()) == strip_timing(full)
    # one provenance entry per start; only the start that finished the run has its end
    starts = json.loads((tmp_path / "cut" / PROVENANCE).read_text())["starts"]
    assert len(starts) == 2 and "finished" not in starts[0] and starts[1]["cpu_seconds"] > 0


def test_resume_takes_another_thread_count_but_no_other_change(demos, tmp_path):
    """The thread count is a property of the machine a run continues on, like its device; a changed
    training setting would make the folder two runs in one."""
    _cut(_cfg("pear-irl", demos, steps=450), tmp_path / "cut")
    with pytest.raises(UsageError, match="started with another config"):
        Trainer(_cfg("pear-irl", demos, steps=450, batch_size=16), tmp_path / "cut").resume()
    t = Trainer(_cfg("pear-irl", demos, steps=450, threads=2), tmp_path / "cut")
    assert t.resume()
    assert t.run()[-1]["final"]
    starts = json.loads((tmp_path / "cut" / PROVENANCE).read_text())["starts"]
    assert [s["machine"]["torch_threads"] for s in starts] == [1, 2]
    assert json.loads((tmp_path / "cut" / "config.json").read_text())["threads"] == 2


def test_run_folder_records_revision_versions_and_machine(demos, tmp_path):
    import pear.learn.provenance as prov
    Trainer(_cfg("pear-bc", demos, threads=1), tmp_path / "run").run()
    (entry,) = json.loads((tmp_path / "run" / PROVENANCE).read_text())["starts"]
    assert entry["versions"]["torch"].split("+")[0] == torch.__version__.split("+")[0]
    assert entry["versions"]["mujoco"] and entry["versions"]["gymnasium"] and entry["versions"]["pear-hrl"]
    assert entry["machine"]["torch_threads"] == 1 and entry["machine"]["cpus"] == os.cpu_count()
    assert entry["machine"]["cpu"] == prov.cpu_model() and entry["machine"]["cpu"]
    git = prov.git_state()
    assert entry["git"]["revision"] == git["revision"] and entry["git"]["dirty"] == git["dirty"]
    if git["revision"] is not None:  # tests run from a checkout
        assert len(git["revision"]) == 40 and isinstance(git["dirty"], bool)
    assert entry["finished"] >= entry["started"] and entry["wall_time"] > 0


def test_async_evaluation_equals_in_process(demos, tmp_path, monkeypatch):
    """Grid evaluations in forked children (the default) give the in-process evaluations' metrics."""
    import pear.learn.trainer
    forks = []
    real = pear.learn.forked.ForkedCall.__init__
    monkeypatch.setattr(pear.learn.forked.ForkedCall, "__init__", lambda self, fn: forks.append(1) or real(self, fn))
    forked = Trainer(_cfg("pear-irl", demos), tmp_path / "forked").run()
    here = Trainer(_cfg("pear-irl", demos, eval_async=False), tmp_path / "here").run()
    assert len(forks) == 2  # the grid rows at 0 and 150; the final one is evaluated in the trainer
    assert strip_timing(forked) == strip_timing(here)
    assert strip_timing([json.loads(line) for line in (tmp_path / "forked" / METRICS).read_text().splitlines()]) \
        == strip_timing(here)


def test_evaluation_child_runs_at_the_lowest_priority(demos, tmp_path):
    """The child must never take a core from the trainer's threads: it runs at nice 19, the final
    evaluation (in the trainer) at the trainer's own priority."""
    trainer = Trainer(_cfg("pear-bc", demos), tmp_path / "r")
    evaluate_now = trainer._eval_fields
    trainer._eval_fields = lambda final: {**evaluate_now(final), "nice": os.nice(0)}
    rows = trainer.run()
    assert [r["nice"] for r in rows] == [min(19, os.nice(0) + 19)] * (len(rows) - 1) + [os.nice(0)]


def test_failed_evaluation_child_stops_the_run(demos, tmp_path):
    from pear.errors import PearError
    trainer = Trainer(_cfg("pear-bc", demos), tmp_path / "r")
    trainer._eval_fields = lambda final: 1 / 0  # raises in the child
    with pytest.raises(PearError, match="evaluation process failed: ZeroDivisionError"):
        trainer.run()
    assert trainer._eval_job is None


@pytest.mark.parametrize("algo", ["pear-bc", "pear-irl"])
def test_cli_train_eval_relabel(algo, demos, tmp_path):
    run = tmp_path / "run"
    argv = ["train", "--algo", algo, "--env", ENV, "--demos", str(demos), "--out", str(run), "--json", *as_sets(SMALL)]
    assert cli(argv) == 0
    rows = [json.loads(line) for line in (run / METRICS).read_text().splitlines()]
    assert rows[-1]["env_steps"] == 300
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["algo"] == algo and cfg["sac"]["hidden"] == [32, 32]
    assert json.loads((run / "env.json").read_text()) == {"env": ENV, "env_kwargs": {}}
    assert json.loads((run / "demos.json").read_text()) == json.loads(json.dumps(describe(demos)))
    # a second train into the same folder needs --resume; with it, the finished run has nothing to do
    assert cli(argv) == 2
    assert cli(argv + ["--resume"]) == 0
    # load the checkpoint into a fresh process-like state and evaluate
    assert cli(["eval", "--run", str(run), "--episodes", "5", "--json"]) == 0
    # the run cut one segment per demo (the cpu preset); relabel asks its critic for the adaptive cut
    out = tmp_path / "dg.h5"
    assert cli(["relabel", "--run", str(run), "--demos", str(demos), "--out", str(out),
                "--set", "relabel=adaptive"]) == 0
    with h5py.File(out) as f:
        relabel = json.loads(f.attrs["relabel"])
        assert relabel["env_steps"] == 300 and relabel["relabel"] == "adaptive"
        g = f["demo_0"]
        subs = g["subgoal_indices"][()]
        assert subs[-1] == len(g["states"]) and (np.diff(subs) > 0).all()
        assert len(g["score_offsets"]) == len(g["score_init"]) + 1 == len(subs) + 1
        np.testing.assert_array_equal(g["score_init"][1:], subs[:-1])


def test_resume_after_kill_9_equals_uninterrupted(demos, tmp_path):
    """A real `pear train` process killed with SIGKILL after its second checkpoint, then --resume."""
    over = {**SMALL, "steps": 600, "updates_per_episode": 40}
    full = Trainer(_cfg("pear-bc", demos, **over), tmp_path / "full").run()
    run = tmp_path / "killed"
    argv = [sys.executable, "-m", "pear_cli", "train", "--algo", "pear-bc", "--env", ENV, "--demos", str(demos),
            "--out", str(run), "--json", *as_sets(over)]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent), "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        metrics = run / METRICS
        if metrics.exists() and len(metrics.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert cli(argv[3:] + ["--resume"]) == 0
    resumed = [json.loads(line) for line in (run / METRICS).read_text().splitlines()]
    assert strip_timing(resumed) == strip_timing(full)


def test_checkpoint_load_reproduces_policy(demos, tmp_path):
    from pear.learn.evaluation import evaluate
    from pear.learn.trainer import load_run
    trainer = Trainer(_cfg("pear-irl", demos), tmp_path / "r")
    trainer.run()
    loaded, _ = load_run(tmp_path / "r")
    x = np.random.default_rng(0).standard_normal((7, 3))
    for a, b in zip(trainer.agent.levels, loaded.agent.levels):
        ga = np.random.default_rng(1).standard_normal((7, 2))
        assert np.array_equal(a.act(x, ga, True), b.act(x, ga, True))
    assert evaluate(trainer.eval_env, trainer.agent, "test", 4) == evaluate(loaded.eval_env, loaded.agent, "test", 4)


@pytest.mark.parametrize("action", ["prev", "init"])
def test_subgoal_scorer_matches_direct_critic_calls(demos, tmp_path, action):
    """The batched scorer gives the critic's values on
    the directly built inputs, and the lockstep, per-demo and per-candidate relabelers agree."""
    trainer = Trainer(_cfg("pear-irl", demos, steps=150, relabel="adaptive", relabel_action=action, q_thresh=-2.0,
                           relabel_normalize=False), tmp_path / "r")
    trainer.run()
    agent, low = trainer.agent, trainer.agent.low
    d, init, cand = agent.demos[1], 2, np.array([3, 5, 8])
    got, = agent.subgoal_scorer()([(1, init, cand)])
    x = low.inputs(np.repeat(d.obs[init:init + 1], 3, 0), d.ag[cand])
    a = low.mean_action(low.inputs(d.obs[cand - 1], d.ag[cand]) if action == "prev" else x)
    np.testing.assert_allclose(got, low.sac.q_values(x, a).numpy(), rtol=1e-5, atol=1e-6)
    cuts = [agent.segments(mode) for mode in ("lockstep", "per_demo", "per_candidate")]
    assert cuts[0] == cuts[1] == cuts[2]


def test_show_config_prints_the_resolved_fields_and_trains_nothing(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli(["train", "--algo", "pear-bc", "--env", "maze", "--set", "psi=0.5", "--set", "sac.tau=0.1",
                "--show-config", "--json"]) == 0
    cfg = json.loads(capsys.readouterr().out)
    assert (cfg["algo"], cfg["imitation"]["term"], cfg["sac"]["rl_scale"], cfg["imitation"]["psi"],
            cfg["sac"]["bf16"], cfg["sac"]["tau"]) == ("pear-bc", "bc", 0.1, 0.5, False, 0.1)
    assert cli(["train", "--algo", "pear-irl", "--env", "pick", "--show-config"]) == 0
    out = capsys.readouterr().out
    assert "imitation.disc_lr" in out and "imitation.term (il)" in out and not (tmp_path / "runs").exists()


def test_config_groups_flat_and_dotted_names_and_older_flat_files(demos, tmp_path):
    """One field, three spellings: flat (--set psi), dotted (imitation.psi), nested JSON; a flat config.json
    of an older run loads to the same config, missing fields at their defaults."""
    from pear.learn.config import TrainConfig

    a = resolve("pear-bc", "pick", "cpu", {"psi": 0.3, "relabel": "adaptive", "relabel_window": 5})
    b = resolve("pear-bc", "pick", "cpu", {"imitation.psi": 0.3, "relabel.mode": "adaptive", "relabel.cap": 5})
    assert a == b and a.imitation.psi == 0.3 and a.relabel.cap == 5
    assert TrainConfig.from_dict(json.loads(a.to_json())) == a
    flat = a.flat()
    assert TrainConfig.from_dict(flat) == a and flat["relabel_window"] == 5 and flat["il"] == "bc"
    old = {k: v for k, v in flat.items() if k not in ("actor_beta1", "q_low", "target_entropy")}
    assert TrainConfig.from_dict(old) == a
    with pytest.raises(UsageError, match="unknown config key 'sac.psi'"):
        resolve("pear-bc", "pick", "cpu", {"sac.psi": 0.3})
    trainer = Trainer(_cfg("pear-bc", demos), tmp_path / "run")  # the SAC core is configured by the group itself
    assert trainer.agent.low.sac.cfg is trainer.cfg.sac


@pytest.mark.parametrize("argv,code", [
    (["train", "--algo", "nope", "--env", ENV], 2),
    (["train", "--algo", "pear-bc", "--env", ENV, "--demos", "/nonexistent.h5"], 2),
    (["train", "--algo", "pear-bc", "--env", ENV, "--set", "no_such_key=1"], 2),
    (["train", "--algo", "pear-bc", "--env", ENV, "--set", "steps=abc"], 2),
    (["train", "--algo", "pear-bc", "--env", ENV, "--set", "il_high=gail"], 2),
    (["train", "--algo", "pear-bc", "--env", ENV, "--set", "relabel=sometimes"], 2),
    (["eval", "--run", "/nonexistent-run"], 2),
])
def test_bad_inputs_exit_with_usage_error(argv, code, capsys):
    assert cli(argv) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")


def test_learning_signal_flat_her(tmp_path):
    """Flat SAC+HER solves the point mass within a few thousand steps: the core learns."""
    torch.manual_seed(0)
    cfg = resolve("flat", ENV, "cpu", {**SMALL, "steps": 2400, "eval_every": 2400, "eval_episodes": 20,
                                       "final_eval_episodes": 20, "hidden": (64, 64), "batch_size": 128,
                                       "updates_per_episode": 20, "rl_scale": 1.0})
    rows = Trainer(cfg, tmp_path / "flat").run()
    assert rows[-1]["test_success"] >= 0.8


def test_training_env_takes_the_demo_files_env_options(tmp_path):
    """Demos collected with env options (maze goal_mode=fixed) train and evaluate on that same env."""
    from pear.workflows.collect import collect
    import pear.envs
    from pear.learn.trainer import demo_env_kwargs

    path = tmp_path / "maze_fixed.h5"
    collect("maze-v0", 1, path, env_kwargs={"goal_mode": "fixed"})
    cfg = resolve("pear-bc", "maze-v0", overrides={"demos": str(path)})
    kwargs = demo_env_kwargs(cfg)
    assert kwargs == {"goal_mode": "fixed"}
    assert pear.envs.make(cfg.env, **kwargs).goal_mode == "fixed"
    with pytest.raises(UsageError, match="holds demos of pear/Maze-v0, but env pick is pear/Pick-v0"):
        demo_env_kwargs(resolve("pear-bc", "pick", overrides={"demos": str(path)}))


@pytest.mark.parametrize("augment, n_maps", [("reflect", 4), ("dihedral", 8)])
def test_augment_reflect_mirrors_maze_rows_and_needs_an_env_that_can(demos, tmp_path, augment, n_maps):
    """augment=reflect/dihedral: the maze levels train on mirrored (and transposed) rows (same rewards: the
    maps keep distances); an env without reflect() is a usage error."""
    from pear.workflows.collect import collect

    with pytest.raises(UsageError, match="reflect"):
        Trainer(_cfg("pear-bc", demos, augment=augment), tmp_path / "pm")
    path = tmp_path / "maze.h5"
    collect("maze-v0", 2, path)
    over = {**SMALL, "demos": str(path), "steps": 450, "eval_every": 450, "repopulate_every": 450}
    trainer = Trainer(resolve("pear-bc", "maze-v0", "cpu", {**over, "augment": augment}), tmp_path / "maze")
    rows = trainer.run()
    assert np.isfinite(rows[-1]["low/bc"]) and np.isfinite(rows[-1]["high/bc"])
    for level in (trainer.agent.high, trainer.agent.low):
        plain = level.augment
        level.augment = None
        b = level.batch(np.random.default_rng(4))
        level.augment = plain
        m = level.batch(np.random.default_rng(4))
        assert torch.equal(b["r"], m["r"]) and torch.equal(b["expert"], m["expert"])
        assert not torch.equal(b["x"], m["x"])
    # the high level's actions are subgoal points: mirrored as points (about the grid centre), not negated
    agent, env = trainer.agent, trainer.eval_env
    raw = mix(agent.high.buffer.sample(64, np.random.default_rng(5)), None)
    out = agent.high.augment(raw, np.random.default_rng(6))
    flip = np.random.default_rng(6).integers(n_maps, size=64)
    want = env.reflect(raw["obs"], [agent.to_goal(raw["act"])], None, flip)[1][0]
    np.testing.assert_allclose(agent.to_goal(out["act"]), np.clip(want, agent.spec.goal_low, agent.spec.goal_high),
                               atol=1e-5)
    moved = flip > 0
    assert not np.allclose(agent.to_goal(out["act"])[moved], agent.to_goal(raw["act"])[moved])


def test_relative_subgoals_are_offsets_from_the_achieved_goal(demos, tmp_path):
    """subgoal_range r: a proposal is the achieved goal + r * u (clipped to the goal box), D_g's expert actions
    are the expert subgoals' offsets / r, and augmentation maps them as the difference of two mapped points."""
    from pear.workflows.collect import collect

    with pytest.raises(UsageError, match="subgoal_range"):
        Trainer(_cfg("pear-bc", demos, subgoal_range=-0.1), tmp_path / "neg")
    path = tmp_path / "maze.h5"
    collect("maze-v0", 2, path)
    r = 0.15
    over = {**SMALL, "demos": str(path), "steps": 450, "eval_every": 450, "repopulate_every": 450,
            "augment": "dihedral", "subgoal_range": r, "margin_level": "high"}
    trainer = Trainer(resolve("pear-bc", "maze-v0", "cpu", over), tmp_path / "maze")
    rows = trainer.run()
    assert np.isfinite(rows[-1]["high/bc"]) and np.isfinite(rows[-1]["high/margin_gap"])
    agent, env = trainer.agent, trainer.eval_env
    lo, hi = agent.spec.goal_low, agent.spec.goal_high
    obs, _ = env.reset(seed=3)
    agent.reset(obs)
    agent.act(obs, deterministic=True)
    np.testing.assert_allclose(agent.subgoal, np.clip(obs["achieved_goal"] + r * agent.subgoal_unit, lo, hi))
    hl = agent.dg.hl
    np.testing.assert_allclose(agent.high.expert.data["act"], np.clip((hl["subgoal"] - hl["ag"]) / r, -1, 1), atol=1e-6)
    # mapped rows: the offset of the mapped expert subgoal from the mapped achieved goal (points about the centre)
    b = {"obs": hl["obs"], "goal": hl["goal"], "act": agent.high.expert.data["act"], "next_obs": hl["next_obs"]}
    out = agent.high.augment(b, np.random.default_rng(6))
    flip = np.random.default_rng(6).integers(8, size=len(hl["obs"]))
    _, (sub, ag), _ = env.reflect(hl["obs"], [hl["subgoal"], hl["ag"]], None, flip)
    np.testing.assert_allclose(out["act"], np.clip((sub - ag) / r, -1, 1), atol=1e-5)
    moved = (flip > 0) & (np.abs(b["act"][:, :2]).max(1) > 0.1)
    assert moved.sum() > 10 and not np.allclose(out["act"][moved], b["act"][moved])


def test_fresh_training_configurations(demos, tmp_path):
    """train_configs=fresh: maze training episodes run on new layouts (the env's last reset was an explicit
    configuration), the same seed gives the same metrics; an env that cannot draw them is a usage error."""
    from pear.workflows.collect import collect

    with pytest.raises(UsageError, match="fresh"):
        Trainer(_cfg("pear-bc", demos, train_configs="fresh"), tmp_path / "pm")
    path = tmp_path / "maze.h5"
    collect("maze", 2, path)
    over = {**SMALL, "demos": str(path), "steps": 450, "eval_every": 450, "repopulate_every": 450,
            "train_configs": "fresh"}
    trainer = Trainer(resolve("pear-bc", "maze", "cpu", over), tmp_path / "a")
    rows = trainer.run()
    assert trainer.env.configuration == ("custom", -1)
    assert strip_timing(Trainer(resolve("pear-bc", "maze", "cpu", over), tmp_path / "b").run()) == strip_timing(rows)


def test_device_cpu_is_todays_run_and_cuda_without_a_gpu_is_a_usage_error(demos, tmp_path, capsys):
    """--device cpu trains exactly what the default did; asking for CUDA where torch sees none is one line,
    exit 2, before any work (train, eval, relabel, bench update)."""
    argv = lambda out, *extra: ["train", "--algo", "pear-bc", "--env", ENV, "--demos", str(demos), "--out", str(out),
                                "--json", *as_sets(SMALL), *extra]
    assert cli(argv(tmp_path / "default")) == 0 and cli(argv(tmp_path / "cpu", "--device", "cpu")) == 0
    rows = lambda out: strip_timing([json.loads(x) for x in (out / METRICS).read_text().splitlines()])
    assert rows(tmp_path / "default") == rows(tmp_path / "cpu")
    starts = json.loads((tmp_path / "cpu" / PROVENANCE).read_text())["starts"]
    assert starts[0]["machine"]["device"] == "cpu"
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    capsys.readouterr()
    for cmd in (argv(tmp_path / "gpu", "--device", "cuda"),
                ["eval", "--run", str(tmp_path / "cpu"), "--device", "cuda"],
                ["relabel", "--run", str(tmp_path / "cpu"), "--demos", str(demos), "--out", str(tmp_path / "dg.h5"),
                 "--device", "cuda:0"],
                ["bench", "update", "--updates", "1", "--repeats", "1", "--device", "cuda"]):
        assert cli(cmd) == 2, cmd
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: --device cuda") and "no CUDA device" in err[0]
    assert not (tmp_path / "gpu").exists() and not (tmp_path / "dg.h5").exists()
    assert cli(argv(tmp_path / "bad", "--device", "tpu")) == 2


def test_checkpoints_load_onto_the_requested_device(demos, tmp_path, monkeypatch):
    """Every checkpoint and snapshot read maps its tensors onto the device asked for, so a run saved on a
    GPU loads on a CPU and the reverse."""
    from pear.learn.run_folder import list_snapshots, load_snapshot
    from pear.learn.trainer import load_run

    Trainer(_cfg("pear-irl", demos), tmp_path / "run").run()
    seen = []
    real = torch.load
    monkeypatch.setattr(torch, "load", lambda *a, **kw: seen.append(kw.get("map_location")) or real(*a, **kw))
    trainer, _ = load_run(tmp_path / "run", device="cpu")
    assert Trainer(_cfg("pear-irl", demos), tmp_path / "run", device="cpu").resume()
    load_snapshot(list_snapshots(tmp_path / "run")[-1][1])
    assert seen == [torch.device("cpu"), torch.device("cpu"), "cpu"]
    assert all(p.device.type == "cpu" for p in trainer.agent.low.sac.parameters())


def test_tensorboard_gets_the_metrics_rows_scalars(demos, tmp_path):
    """--tensorboard writes every number of every metrics row at its env steps, read back with
    TensorBoard's own reader."""
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run, board = tmp_path / "run", tmp_path / "tb"
    assert cli(["train", "--algo", "pear-irl", "--env", ENV, "--demos", str(demos), "--out", str(run), "--json",
                "--tensorboard", str(board), *as_sets(SMALL)]) == 0
    rows = [json.loads(line) for line in (run / METRICS).read_text().splitlines()]
    acc = EventAccumulator(str(board))
    acc.Reload()
    for key in ("test_success", "train_success", "low/loss_q", "high/disc", "wall_time"):
        events = acc.Scalars(key)
        want = [(r["env_steps"], r[key]) for r in rows if isinstance(r.get(key), (int, float))]
        assert [e.step for e in events] == [step for step, _ in want], key
        assert [e.value for e in events] == pytest.approx([v for _, v in want], rel=1e-6), key


def test_tensorboard_without_the_package_is_one_line(demos, tmp_path, monkeypatch, capsys):
    import builtins

    real = builtins.__import__
    monkeypatch.setattr(builtins, "__import__", lambda name, *a, **kw: (_ for _ in ()).throw(ImportError(name))
                        if name.startswith("torch.utils.tensorboard") else real(name, *a, **kw))
    assert cli(["train", "--algo", "pear-bc", "--env", ENV, "--demos", str(demos), "--out", str(tmp_path / "r"),
                "--tensorboard", str(tmp_path / "tb"), *as_sets(SMALL)]) == 2
    assert capsys.readouterr().err.strip() == "error: --tensorboard needs TensorBoard: pip install 'pear-hrl[tensorboard]'"


def test_the_final_row_holds_both_protocols(demos, tmp_path):
    """The final row evaluates final_eval_train_episodes train configurations (the authors' protocol) beside the
    held-out ones, the grid rows eval_train_episodes; 0 takes the grid's number; the cpu preset asks for 100."""
    assert resolve("pear-bc", "maze", "cpu").eval.final_train_episodes == 100
    assert resolve("pear-bc", "kitchen", "cpu").eval.final_train_episodes == 1  # the authors' kitchen: one start
    for final_train, expected in ((5, 5), (0, SMALL["eval_train_episodes"])):
        rows = Trainer(_cfg("pear-bc", demos, final_eval_train_episodes=final_train), tmp_path / str(final_train)).run()
        grid, final = [r for r in rows if not r.get("final")], rows[-1]
        assert final["final"] and (final["test_episodes"], final["train_episodes"]) == (SMALL["final_eval_episodes"], expected)
        assert {r["train_episodes"] for r in grid} == {SMALL["eval_train_episodes"]}


@pytest.mark.parametrize("mode", ["given", "relabelled"])
def test_norm_goals_relabelled_gives_a_fixed_goal_the_spread_of_hers(mode):
    """norm_goals=relabelled: the goal columns' statistics also hold the achieved goals HER relabels with, k per
    given goal, so a task's fixed goal does not leave them at the std floor (where every relabelled goal clips)."""
    cfg = resolve("flat", ENV, "cpu", {**SMALL, "norm_goals": mode})
    reward = lambda ag, g: -(np.linalg.norm(ag - g, axis=-1) > 0.05).astype(np.float32)  # noqa: E731
    level = Level(3, 2, 2, cfg.sac, cfg, 1000, reward, margin=False, il="none")
    roll, goal = _Rollout(), np.array([1.0, -1.0])
    ags = np.stack([np.linspace(0.0, 0.9, 11), np.zeros(11)], 1)
    roll.start(np.zeros(3), ags[0])
    for t in range(1, 11):
        roll.step(goal, np.zeros(2), np.full(3, t, float), ags[t], False)
    roll.flush(level)
    k = cfg.replay.her_k
    mean, std = level.norm.mean[3:].numpy(), level.norm.std[3:].numpy()
    if mode == "given":
        np.testing.assert_allclose(mean, goal, atol=1e-6)
        np.testing.assert_allclose(std, level.norm.eps, atol=1e-6)  # no spread: the floor
    else:
        goals = np.concatenate([np.tile(goal, (10, 1))] + [ags[1:]] * k)
        np.testing.assert_allclose(mean, goals.mean(0), atol=1e-5)
        np.testing.assert_allclose(std, np.maximum(goals.std(0), level.norm.eps), atol=1e-5)
        assert std.min() > 0.1
    np.testing.assert_allclose(level.norm.mean[:3].numpy(), np.arange(10).mean(), atol=1e-5)  # obs: unweighted
