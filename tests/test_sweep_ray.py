"""`pear sweep --launcher ray`: the tiny two-job suite of test_suites.py (its demo file collected by the first
job) as real `pear train` jobs on a local Ray instance started by the test (a real cluster of one node, not a
mock), then a second invocation that finds the cluster through RAY_ADDRESS and does no work. The grid and
resume logic are the launcher-independent part, tested on the local launcher in test_sweep.py.

Skipped with a reason where Ray is not installed (pip install 'pear-hrl[ray]'), unless PEAR_REQUIRE_EXTRAS=1
(CI), where a missing Ray is a failure.
"""

import importlib.util
import json
import os

import pytest

from test_suites import ENV, NAMES, TINY, sweep
from test_sweep import _mtimes

if importlib.util.find_spec("ray") is None:
    if os.environ.get("PEAR_REQUIRE_EXTRAS") == "1":
        raise ImportError("ray is required (PEAR_REQUIRE_EXTRAS=1): pip install 'pear-hrl[ray]'")
    pytest.skip("Ray not installed (pip install 'pear-hrl[ray]')", allow_module_level=True)

import ray  # noqa: E402


@pytest.mark.slow
def test_a_suite_through_a_local_ray_cluster_then_nothing_to_do(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    ctx = ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        address = ctx.address_info["gcs_address"]
        args = ("--suite", "tiny.toml", "--launcher", "ray", "--json")
        done = json.loads(sweep(*args, "--ray-address", address, "--harvest", "results", cwd=tmp_path).stdout)
        assert done["counts"]["ran"] == 2 and sorted(p.name for p in (tmp_path / "results").iterdir()) == NAMES
        before = _mtimes(tmp_path / "runs")
        again = json.loads(sweep(*args, cwd=tmp_path, env={**ENV, "RAY_ADDRESS": address}).stdout)
        assert again["counts"]["skipped"] == 2 and _mtimes(tmp_path / "runs") == before
    finally:
        ray.shutdown()
