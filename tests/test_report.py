"""`pear report` over synthetic run folders: aggregation over seeds, IQM, figures, one-line errors;
subgoal pictures from a real (tiny) run."""

import ctypes.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pear.envs import REGISTRY
from pear.errors import UsageError
from pear.learn.presets import resolve
from pear.workflows.report_figures import ablation_axes
from pear.workflows.report_runs import find_runs
from pear.workflows.report_stats import iqm, iqm_ci, markdown_table, summary, table_algo_by_env, table_by_env
from pear_cli.app import run


def make_run(root, env, algo, seed, finals, preset="cpu"):
    """A run folder as `pear train` writes one: the preset's resolved config (where the env has one)."""
    d = root / f"{env}-{algo}-s{seed}" if preset == "cpu" else root / f"{env}-{algo}-{preset}-s{seed}"
    d.mkdir(parents=True)
    try:
        cfg = json.loads(resolve(algo, env, preset).to_json())
    except UsageError:  # an env variant name (maze_fixed): the report labels it from env.json
        cfg = {"env": env, "algo": algo}
    (d / "config.json").write_text(json.dumps({**cfg, "seed": seed}))
    if env in REGISTRY:  # as `pear train` records it: the env id, which names the version
        (d / "env.json").write_text(json.dumps({"env": env, "env_id": REGISTRY[env].env_id, "env_kwargs": {}}))
    rows = [{"env_steps": 100 * (i + 1), "test_success": v, "nonstationarity": 1 - v} for i, v in enumerate(finals)]
    rows.append(dict(rows[-1], final=True))
    (d / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")


def test_iqm_and_bootstrap():
    assert iqm(np.array([0.0, 1.0, 2.0, 3.0])) == pytest.approx(1.5)
    assert iqm(np.array([0.0, 0.5, 0.5, 0.5, 100.0, 0.5, 0.5, 0.5])) == pytest.approx(0.5)
    point, lo, hi = iqm_ci(np.array([0.2, 0.4, 0.6, 0.8]))
    assert point == pytest.approx(0.5) and 0.2 <= lo <= point <= hi <= 0.8


def test_summary_over_seeds_and_report_files(tmp_path, capsys):
    for seed, final in enumerate([0.6, 0.8, 1.0]):
        make_run(tmp_path / "runs", "pick", "pear-irl", seed, [0.0, 0.3, final])
    make_run(tmp_path / "runs", "pick", "pear-bc", 0, [0.0, 0.1, 0.2])
    rows = {r["algo"]: r for r in summary(find_runs([tmp_path / "runs"]))}
    irl = rows["pear-irl"]
    assert irl["n"] == 3 and irl["mean"] == pytest.approx(0.8) and (irl["min"], irl["max"]) == (0.6, 1.0)
    out = tmp_path / "report"
    assert run(["report", str(tmp_path / "runs"), "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["runs"] == 4
    for name in ("test_success_pick.png", "nonstationarity_pick.png", "summary.json", "summary.md"):
        assert (out / name).stat().st_size > 0
    assert "PEAR-IRL · one segment" in (out / "summary.md").read_text()


def test_table_has_train_success_paper_number_and_minutes(tmp_path):
    """The paper-table columns: test mean (range), the final row's train success, SPEC §6's number (train
    protocol marked for bin), minutes per run."""
    for seed, (test, train, wall) in enumerate([(0.5, 0.7, 600.0), (0.7, 0.9, 900.0)]):
        make_run(tmp_path / "runs", "bin", "pear-irl", seed, [0.1, test])
        d = tmp_path / "runs" / f"bin-pear-irl-s{seed}"
        rows = [json.loads(line) for line in (d / "metrics.jsonl").read_text().splitlines()]
        rows[-1].update(train_success=train, wall_time=wall)
        (d / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (row,) = summary(find_runs([tmp_path / "runs"]))
    assert row["mean"] == pytest.approx(0.6) and row["train_mean"] == pytest.approx(0.8)
    assert row["paper"] == 0.79 and row["paper_protocol"] == "train"
    assert row["wall_time_s"] == pytest.approx(750.0) and row["wall_time_max_s"] == 900.0
    line = markdown_table([row]).splitlines()[-1]
    assert "| PEAR-IRL · one segment | 2 | 0.60, range 0.50–0.70, ×2 |" in line and "| 0.80 |" in line
    assert "0.79 †" in line and "12.5 (15.0)" in line
    wide = table_by_env([row, dict(row, env="maze", algo="pear-bc", method="PEAR-BC · one segment", paper=0.57,
                                   paper_protocol="test")]).splitlines()
    assert wide[0].startswith("| env | PEAR-IRL · one segment: test (paper) | train | min/run |")
    assert wide[2] == "| maze | – | – | – | _0.60, range 0.50–0.70, ×2_ (0.57) | 0.80 | 12.5 |"
    assert wide[3] == "| bin | _0.60, range 0.50–0.70, ×2_ (0.79 †) | 0.80 | 12.5 | – | – | – |"
    narrow = table_algo_by_env([row, dict(row, env="maze", algo="bc", method="BC", n=1, paper=None,
                                          paper_protocol="test")]).splitlines()
    assert narrow[0] == "| method | maze | bin |"
    assert narrow[2] == "| PEAR-IRL · one segment | – | _0.60, range 0.50–0.70, ×2_ (0.79 †); train 0.80 |"
    assert narrow[3] == "| BC | _0.60 ×1_ | – |"


def test_env_variants_are_separate_curves(tmp_path):
    """Runs of one env with different env options (env.json) are never pooled as seeds of one curve."""
    make_run(tmp_path / "runs", "maze", "pear-bc", 0, [0.1, 0.2])
    make_run(tmp_path / "runs", "maze_fixed", "pear-bc", 0, [0.3, 0.4])
    fixed = tmp_path / "runs" / "maze_fixed-pear-bc-s0"
    (fixed / "config.json").write_text(json.dumps({"env": "maze", "algo": "pear-bc", "seed": 0}))
    (fixed / "env.json").write_text(json.dumps({"env": "maze", "env_id": REGISTRY["maze"].env_id,
                                                "env_kwargs": {"goal_mode": "fixed"}}))
    rows = {r["env"]: r for r in summary(find_runs([tmp_path / "runs"]))}
    assert set(rows) == {"maze", "maze+goal_mode=fixed"}
    assert rows["maze"]["n"] == rows["maze+goal_mode=fixed"]["n"] == 1
    assert rows["maze+goal_mode=fixed"]["mean"] == pytest.approx(0.4)


def test_runs_that_change_the_preset_are_separate_curves(tmp_path):
    """A --set that changes learning (il_high, steps) names a variant; seed, threads and bf16 do not."""
    make_run(tmp_path / "runs", "pick", "pear-irl", 0, [0.1, 0.2])
    make_run(tmp_path / "runs", "pick", "pear-irl", 1, [0.3, 0.4])
    make_run(tmp_path / "runs", "pick", "pear-irl", 2, [0.5, 0.6])
    for seed, extra in ((1, {"threads": 2, "bf16": False, "preset": "cpu"}), (2, {"il_high": "bc", "steps": 20000})):
        cfg_file = tmp_path / "runs" / f"pick-pear-irl-s{seed}" / "config.json"
        cfg_file.write_text(json.dumps({**json.loads(cfg_file.read_text()), **extra}))
    rows = {r["algo"]: r for r in summary(find_runs([tmp_path / "runs"]))}
    assert set(rows) == {"pear-irl", "pear-irl+il_high=bc+steps=20000"}
    assert rows["pear-irl"]["n"] == 2


def test_a_variant_label_spells_its_values_as_set_takes_them(tmp_path):
    """`+q_thresh=-10`, not `-10.0`; `false`, not `False`; widths as `512,512`: a label can be typed back."""
    make_run(tmp_path / "runs", "pick", "pear-irl", 0, [0.1, 0.2])
    cfg_file = tmp_path / "runs" / "pick-pear-irl-s0" / "config.json"
    extra = {"q_thresh": -10.0, "relabel_normalize": False, "q_normalize": False, "hidden": [512, 512], "psi": 0.005}
    cfg_file.write_text(json.dumps({**json.loads(cfg_file.read_text()), **extra}))
    [row] = summary(find_runs([tmp_path / "runs"]))
    assert row["algo"] == "pear-irl+hidden=512,512+psi=0.005+q_normalize=false+q_thresh=-10+relabel_normalize=false"


def test_runs_on_noisy_demos_are_a_variant_and_the_demo_files_path_is_not(tmp_path):
    """demos.json (the demo file's `dataset info`) with a share of noisy episodes names a variant; the same
    plain demos under another path pool as seeds."""
    for seed, args in ((0, {}), (1, {}), (2, {"noisy_share": 0.25, "noise_std": 0.3})):
        make_run(tmp_path / "runs", "pick", "pear-irl", seed, [0.1, 0.2])
        run_dir = tmp_path / "runs" / f"pick-pear-irl-s{seed}"
        cfg = json.loads((run_dir / "config.json").read_text())
        (run_dir / "config.json").write_text(json.dumps({**cfg, "demos": f"/machine{seed}/pick_demos.h5"}))
        (run_dir / "demos.json").write_text(json.dumps({"episodes": 100, "env_args": {"env_name": "pick", **args}}))
    rows = {r["algo"]: r["n"] for r in summary(find_runs([tmp_path / "runs"]))}
    assert rows == {"pear-irl": 2, "pear-irl+noisy_share=0.25,std=0.3": 1}


def test_kitchen_runs_on_its_standard_noisy_demos_are_the_preset_and_plain_demos_are_the_variant(tmp_path):
    """The kitchen's standard collection puts noise on every attempt (one start would repeat one demo): runs
    on it pool with the preset's seeds under the paper's number; runs on plain demos are `noisy_share=0`."""
    for seed, args in ((0, {"noisy_share": 1.0, "noise_std": 0.05}), (1, {"noisy_share": 1.0, "noise_std": 0.05}),
                       (2, {})):
        make_run(tmp_path / "runs", "kitchen", "pear-bc", seed, [0.1, 0.2])
        run_dir = tmp_path / "runs" / f"kitchen-pear-bc-s{seed}"
        (run_dir / "env.json").write_text(json.dumps({"env": "kitchen", "env_id": "pear/Kitchen-v1", "env_kwargs": {}}))
        (run_dir / "demos.json").write_text(json.dumps({"episodes": 100, "env_args": {"env_name": "kitchen", **args}}))
    rows = {r["algo"]: r for r in summary(find_runs([tmp_path / "runs"]))}
    assert {a: r["n"] for a, r in rows.items()} == {"pear-bc": 2, "pear-bc+noisy_share=0": 1}
    assert rows["pear-bc"]["paper"] is not None


def test_another_presets_runs_are_a_variant_with_the_papers_number(tmp_path):
    """A `--preset paper` run is never pooled with the cpu preset's seeds; its row still has the paper's number."""
    make_run(tmp_path / "runs", "pick", "pear-irl", 0, [0.1, 0.2])
    make_run(tmp_path / "runs", "pick", "pear-irl", 0, [0.3, 0.8], preset="paper")
    rows = {r["algo"]: r for r in summary(find_runs([tmp_path / "runs"]))}
    assert set(rows) == {"pear-irl", "pear-irl+preset=paper"}
    assert rows["pear-irl+preset=paper"]["mean"] == pytest.approx(0.8)
    assert rows["pear-irl+preset=paper"]["paper"] == rows["pear-irl"]["paper"] == 0.92


def test_a_field_missing_from_an_older_config_is_its_default_not_the_presets(tmp_path):
    """A run written before a field existed ran at the field's default; the preset may set it otherwise
    now (cpu pick PEAR-IRL: norm_inputs=demos), which must not pool the old run with the new seeds."""
    make_run(tmp_path / "runs", "pick", "pear-irl", 0, [0.1, 0.2])
    make_run(tmp_path / "runs", "pick", "pear-irl", 1, [0.3, 0.4])
    cfg_file = tmp_path / "runs" / "pick-pear-irl-s1" / "config.json"
    old = {k: v for k, v in json.loads(cfg_file.read_text()).items() if k != "norm_inputs"}
    cfg_file.write_text(json.dumps(old))
    assert {r["algo"] for r in summary(find_runs([tmp_path / "runs"]))} == {"pear-irl", "pear-irl+norm_inputs=all"}


def test_report_errors(tmp_path, capsys):
    assert run(["report", str(tmp_path / "missing")]) == 2
    assert run(["report", str(tmp_path), "--subgoals", "--snapshot-steps", "10k,20k"]) == 2
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "config.json").write_text("{}")
    (tmp_path / "bad" / "metrics.jsonl").write_text("{not json\n")
    assert run(["report", str(tmp_path / "bad")]) == 3
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith("error: ") for line in lines)


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None and "DISPLAY" not in os.environ,
                    reason="no OpenGL backend: install libosmesa6 (MUJOCO_GL=osmesa) to render on CPU")
def test_subgoal_picture_over_training_from_snapshots(tmp_path):
    """Three panels (start, middle, end) from a real tiny run's snapshots; without snapshots, its checkpoint."""
    demos, run_dir, out = tmp_path / "pick.h5", tmp_path / "runs" / "r", tmp_path / "report"
    py = [sys.executable, "-m", "pear_cli"]
    env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa", OMP_NUM_THREADS="1")
    subprocess.run(py + ["collect", "--env", "pick", "-n", "3", "--out", str(demos)], check=True, capture_output=True)
    subprocess.run(py + ["train", "--algo", "pear-bc", "--env", "pick", "--steps", "150", "--demos", str(demos),
                         "--out", str(run_dir), "--set", "eval_every=50", "--set", "eval_episodes=1",
                         "--set", "eval_train_episodes=1", "--set", "final_eval_episodes=1", "--set", "final_eval_train_episodes=1",
                         "--set", "updates_per_episode=2", "--set", "hidden=64,64", "--set", "relabel=adaptive"],
                   check=True, capture_output=True, env=env)
    snapshots = sorted(p.name for p in (run_dir / "snapshots").iterdir())
    assert len(snapshots) == 4 and snapshots[0] == "step_00000000.pt"  # steps 0, 50, 100 and the final row
    report = py + ["report", str(run_dir), "--out", str(out), "--subgoals", "--json", "--width", "160", "--height", "120"]
    proc = subprocess.run(report, check=True, capture_output=True, text=True, env=env)
    (pic,) = json.loads(proc.stdout)["subgoal_pictures"]
    steps = [int(p.name[5:13]) for p in sorted((run_dir / "snapshots").iterdir())]
    assert [p["env_steps"] for p in pic["panels"]] == steps[1:]  # first after 0, middle, last
    for panel in pic["panels"]:
        # 49 steps / c = 7 (the window cap of c fires before the threshold)
        assert len(panel["subgoals"]) == 7 and all(len(s) == 3 for s in panel["subgoals"])
        assert isinstance(panel["success"], bool) and panel["source"].endswith(".pt")
    import matplotlib.image

    img = matplotlib.image.imread(pic["picture"])
    assert img.shape[:2] == (120 + 40 + 36, 3 * 160) and np.std(img[..., :3]) > 0.02  # title and legend rows

    for p in (run_dir / "snapshots").iterdir():  # an old run: only the checkpoint
        p.unlink()
    assert subprocess.run(report, capture_output=True, env=env).returncode == 2  # the report exists
    proc = subprocess.run(report + ["--overwrite"], check=True, capture_output=True, text=True, env=env)
    (pic,) = json.loads(proc.stdout)["subgoal_pictures"]
    assert [(p["env_steps"], p["source"]) for p in pic["panels"]] == [(steps[-1], "checkpoint")]
    assert matplotlib.image.imread(pic["picture"]).shape[:2] == (160 + 36, 160)


def test_an_ablation_axis_may_share_a_second_changed_field(tmp_path):
    """Runs that all change gamma and differ in psi are a psi axis over the gamma base (a q_thresh sweep with
    relabel_normalize=false); a run alone with two changes is no axis."""
    def variant(seed, **fields):
        make_run(tmp_path, "pick", "pear-bc", seed, [0.1, 0.5])
        d = tmp_path / f"pick-pear-bc-s{seed}"
        cfg = json.loads((d / "config.json").read_text())
        for key, value in fields.items():
            section, name = key.split("__")
            cfg[section][name] = value
        (d / "config.json").write_text(json.dumps(cfg))

    variant(0)
    variant(1, imitation__psi=0.5, sac__gamma=0.9)
    variant(2, imitation__psi=0.2, sac__gamma=0.9)
    variant(3, imitation__psi=0.3, sac__tau=0.5)
    axes = ablation_axes(find_runs([tmp_path]))
    psi = axes[("pick", "pear-bc+gamma=0.9", "psi")]
    assert sorted(label for label, _ in psi) == ["pear-bc+gamma=0.9+psi=0.2", "pear-bc+gamma=0.9+psi=0.5"]
    assert not [key for key in axes if "tau" in key[1] or key[2] == "tau"]


def test_report_page_aggregates_ablations_and_provenance(tmp_path, capsys):
    """index.html carries the hand-computable numbers (mean, IQM), one ablation figure per changed field,
    rliable's profiles over two envs, and each run's revision and command."""
    for env in ("pick", "bin"):
        for seed, final in enumerate([0.0, 0.2, 0.4, 0.6, 1.0]):
            make_run(tmp_path / "runs", env, "pear-bc", seed, [0.1, final])
    for seed, (final, psi) in enumerate([(0.3, 0.5), (0.5, 0.5), (0.7, 0.2)]):  # an ablation: psi changed, two arms
        make_run(tmp_path / "runs", "pick", "pear-bc", 10 + seed, [0.1, final])
        d = tmp_path / "runs" / f"pick-pear-bc-s{10 + seed}"
        cfg = json.loads((d / "config.json").read_text())
        cfg["imitation"]["psi"] = psi
        (d / "config.json").write_text(json.dumps(cfg))
    start = {"argv": ["/x/pear_cli/__main__.py", "train", "--algo", "pear-bc"], "cpu_seconds": 90.0,
             "git": {"revision": "0123456789abcdef", "dirty": True},
             "versions": {"torch": "2.13.0", "mujoco": "3.11.0", "gymnasium": "1.2.0", "pear-hrl": "0.1.0"},
             "machine": {"cpu": "Test CPU", "cpus": 2, "torch_threads": 1, "device": "cpu"}}
    (tmp_path / "runs" / "pick-pear-bc-s0" / "provenance.json").write_text(json.dumps({"starts": [start]}))
    out = tmp_path / "report"
    assert run(["report", str(tmp_path / "runs"), "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    rows = {(r["env"], r["algo"]): r for r in result["summary"]}
    pick = rows[("pick", "pear-bc")]
    # hand-computed: mean of 0, .2, .4, .6, 1 is 0.44; the IQM drops one run at each end: mean(.2, .4, .6) = 0.4
    assert pick["mean"] == pytest.approx(0.44) and pick["iqm"] == pytest.approx(0.4)
    assert pick["iqm_ci95"][0] <= 0.4 <= pick["iqm_ci95"][1] and pick["paper"] == 0.16
    assert rows[("pick", "pear-bc+psi=0.5")]["mean"] == pytest.approx(0.4)
    # over both envs (seeds 0-4, which both have): ten scores, two cut at each end: mean(.2, .2, .4, .4, .6, .6)
    (agg,) = result["aggregates"]
    assert agg["envs"] == ["pick", "bin"] and agg["seeds"] == [0, 1, 2, 3, 4] and agg["iqm"] == pytest.approx(0.4)
    names = {Path(f).name for f in result["figures"]}
    assert {"test_success_pick.png", "performance_profiles.png", "ablation_pick_pear-bc_psi.png"} <= names
    page = (out / "index.html").read_text()
    assert "0.44 [0." in page and "0.40 [" in page and "0123456789 (dirty)" in page
    assert "pear train --algo pear-bc" in page and "Test CPU, 2 CPUs, 1 thread(s)" in page
    for img in re.findall(r'src="([^"]+)"', page):
        assert (out / img).exists()
