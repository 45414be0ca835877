"""Every job of every campaign suite resolves to a valid config, so a typo fails here and not hours into a
campaign; the suites' job lines follow the script's format."""
from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest

from pear.errors import UsageError
from pear.learn.presets import resolve
from pear_cli.common import parse_sets

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "campaign.sh"
SUITES = re.search(r"\(choose: ([^)]*)\)", SCRIPT.read_text()).group(1).split(", ")


def jobs(suite: str) -> list[list[str]]:
    out = subprocess.run(["bash", str(SCRIPT), suite], env={"CAMPAIGN_LIST": "1", "PATH": "/usr/bin:/bin"},
                         capture_output=True, text=True, check=True, cwd=ROOT).stdout
    return [shlex.split(line) for line in out.splitlines()]


def test_suites_named_in_the_error_are_the_suites():
    assert {"paper-table", "paper-table-attempts", "paper-preset", "baselines", "ablations"} <= set(SUITES)
    bad = subprocess.run(["bash", str(SCRIPT), "nonsense"], env={"CAMPAIGN_LIST": "1", "PATH": "/usr/bin:/bin"},
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and bad.stderr.startswith("error: unknown suite nonsense")


@pytest.mark.parametrize("suite", SUITES)
def test_every_job_resolves(suite):
    preset = "paper" if suite == "paper-preset" else "cpu"
    lines = jobs(suite)
    assert lines, f"{suite} lists no job"
    names = set()
    for env, algo, seed, variant, demos, *args in lines:
        assert len(args) % 2 == 0 and all(a == "--set" for a in args[::2]), args
        cfg = resolve(algo, env, preset, {**parse_sets(args[1::2]), "seed": int(seed)})
        assert cfg.env == env and cfg.algo == algo
        assert demos == "-" or re.fullmatch(rf"{env}_\w+", demos)
        names.add(f"{algo}-{env}{'' if variant == '-' else '-' + variant}-s{seed}")
    assert len(names) == len(lines), f"{suite} names two jobs alike"


def test_a_typo_in_a_job_is_caught():
    with pytest.raises(UsageError):
        resolve("pear-irl", "maze", "cpu", parse_sets(["windw=3"]))


def test_a_deadline_that_is_no_time_is_refused_before_any_work():
    bad = subprocess.run(["bash", str(SCRIPT), "ablations"], capture_output=True, text=True, cwd=ROOT,
                         env={"CAMPAIGN_LIST": "1", "CAMPAIGN_UNTIL": "soon", "PATH": "/usr/bin:/bin"})
    assert bad.returncode == 2 and bad.stderr.startswith("error: CAMPAIGN_UNTIL=soon is not a time")
