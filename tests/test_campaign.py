"""Every job of every committed suite (suites/*.toml) resolves to a valid config, so a typo fails here and not
hours into a campaign; scripts/campaign.sh, the wrapper that commits a suite's runs, refuses an unknown one."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from pear.errors import UsageError
from pear.learn.presets import resolve
from pear.overrides import parse_sets
from pear.workflows.suites import load_suite, suite_entries

ROOT = Path(__file__).resolve().parents[1]
SUITES = sorted((ROOT / "suites").glob("*.toml"))


def test_the_suites_are_there():
    names = {p.stem for p in SUITES}
    assert {"paper-table", "paper-table-attempts", "paper-preset", "preset-pairs", "baselines", "ablations",
            "relabel-modes"} <= names


def _resolved(entry: dict):
    """The config a suite job's `pear train` command resolves to."""
    return resolve(entry["algo"], entry["env"], entry["preset"], {**parse_sets(entry["sets"]), "seed": entry["seed"]})


@pytest.mark.parametrize("path", SUITES, ids=lambda p: p.stem)
def test_every_job_resolves(path):
    suite = load_suite(path)
    entries = suite_entries(suite)
    assert entries, f"{path.stem} lists no job"
    for e in entries:
        cfg = _resolved(e)
        assert cfg.env == e["env"] and cfg.algo == e["algo"]
        assert e["demos"] == e["env"] or e["demos"] in suite.get("demos", {}), e["demos"]
    assert len({e["name"] for e in entries}) == len(entries)


@pytest.mark.parametrize("path", SUITES, ids=lambda p: p.stem)
def test_every_committed_run_is_what_its_job_resolves_to_now(path):
    """A preset change must not leave a suite describing runs it no longer makes: a job's committed run
    (results/SUITE/NAME) and the job resolved today differ in no field that names a variant."""
    from pear.workflows.report_runs import algo_label, recorded_env

    ran = 0
    for e in suite_entries(load_suite(path)):
        run = ROOT / "results" / path.stem / e["name"]
        if not (run / "config.json").exists():
            continue
        cfg = json.loads((run / "config.json").read_text())
        cfg["env"] = recorded_env(run, cfg["env"])  # a run made before its env's versions: the v0 it ran
        job = _resolved(e)
        assert algo_label(cfg, run) == algo_label(job.flat()), e["name"]
        ran += 1
    assert ran or not (ROOT / "results" / path.stem).exists()


def test_the_paper_table_suite_is_three_seeds_of_both_pear_variants_on_every_env():
    """Every env, rope and kitchen in both versions: 6 x 2 x 3 jobs, then the 2 harder versions' 2 x 2 x 3; the
    authors' kitchen trains from its standard (varied) demos."""
    entries = suite_entries(load_suite(ROOT / "suites" / "paper-table.toml"))
    assert len(entries) == 48 and [e["name"] for e in entries[:2]] == ["pear-irl-kitchen-s0", "pear-bc-kitchen-s0"]
    assert {e["demos"] for e in entries if e["env"] == "kitchen"} == {"kitchen"}
    assert {e["env"] for e in entries} == {"maze-v0", "pick", "bin", "hollow", "rope-v1", "kitchen", "rope-v0", "kitchen-v0"}


def test_a_typo_in_a_job_is_caught():
    with pytest.raises(UsageError):
        resolve("pear-irl", "maze", "cpu", parse_sets(["windw=3"]))


def test_the_wrapper_refuses_an_unknown_suite_before_any_work():
    bad = subprocess.run(["bash", str(ROOT / "scripts" / "campaign.sh"), "nonsense"], capture_output=True, text=True,
                         cwd=ROOT, env={"PATH": "/usr/bin:/bin"})
    assert bad.returncode == 2 and bad.stderr.startswith("error: unknown suite nonsense (choose: ablations, baselines")


def test_the_kitchen_s_standard_demos_are_varied_and_plain_ones_take_an_explicit_zero():
    """One deterministic start and a deterministic expert: a suite's default kitchen collection adds the
    env's action noise (through `pear collect`'s default), and a table asking for plain demos says 0."""
    from pear.envs import resolve as resolve_env
    from pear.workflows.suites import demo_prepare

    assert resolve_env("kitchen").standard_noise() == (1.0, 0.05)
    assert resolve_env("kitchen-v0").standard_noise() == resolve_env("pick").standard_noise() == (0.0, 0.0)
    assert "--noisy-share" not in demo_prepare({}, "kitchen", Path("data")).args
    suite = load_suite(ROOT / "suites" / "paper-table-attempts.toml")
    args = demo_prepare(suite, "kitchen_identical", Path("data")).args
    assert args[args.index("--noisy-share") + 1:args.index("--noise-std") + 2] == ("0.0", "--noise-std", "0.0")
