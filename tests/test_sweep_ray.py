"""`pear sweep --launcher ray`: the 2 envs x 2 algos x 2 seeds grid of real `pear train` jobs at smoke size on a
local Ray instance started by the test (a real cluster of one node, not a mock), then a second invocation
that finds the cluster through RAY_ADDRESS and does no work.

Skipped with a reason where Ray is not installed (pip install 'pear-hrl[ray]'), unless PEAR_REQUIRE_EXTRAS=1
(CI), where a missing Ray is a failure.
"""

import importlib.util
import os

import pytest

from test_sweep import ENV, _mtimes, assert_grid_done, demos, run_sweep  # noqa: F401  (demos: fixture)

if importlib.util.find_spec("ray") is None:
    if os.environ.get("PEAR_REQUIRE_EXTRAS") == "1":
        raise ImportError("ray is required (PEAR_REQUIRE_EXTRAS=1): pip install 'pear-hrl[ray]'")
    pytest.skip("Ray not installed (pip install 'pear-hrl[ray]')", allow_module_level=True)

import ray  # noqa: E402


@pytest.mark.slow
def test_ray_sweep_on_a_local_ray_instance(demos, tmp_path):
    ctx = ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        address = ctx.address_info["gcs_address"]
        out = tmp_path / "runs"
        summary = run_sweep(out, demos, "--launcher", "ray", "--ray-address", address)
        assert summary["counts"]["ran"] == 8
        assert_grid_done(out, summary)
        before = _mtimes(out)
        again = run_sweep(out, demos, "--launcher", "ray", env={**ENV, "RAY_ADDRESS": address})
        assert again["counts"]["skipped"] == 8
        assert _mtimes(out) == before
    finally:
        ray.shutdown()


@pytest.mark.slow
def test_a_two_job_suite_through_a_local_ray_cluster(tmp_path):
    """The tiny suite of test_suites.py (two jobs, their demo file collected by the first) as Ray tasks."""
    import json
    import time

    from test_suites import NAMES, TINY, sweep

    (tmp_path / "tiny.toml").write_text(TINY)
    t0 = time.perf_counter()
    ctx = ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        address = ctx.address_info["gcs_address"]
        done = json.loads(sweep("--suite", "tiny.toml", "--launcher", "ray", "--ray-address", address,
                                "--harvest", "results", "--json", cwd=tmp_path).stdout)
    finally:
        ray.shutdown()
    assert done["counts"]["ran"] == 2 and sorted(p.name for p in (tmp_path / "results").iterdir()) == NAMES
    assert time.perf_counter() - t0 < 90
