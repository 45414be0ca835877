"""The report as a reader sees it: the grid's cells (honest bold, one average per method over the paper's
envs), a config and seed counted once, method names that say what they are, one colour per method name on a
page, figures whose text does not overlap and whose axes draw something, and pages that load nothing from the
network."""

from __future__ import annotations

import json
import re
import shutil

import pytest

from pear.workflows.report import build_report
from pear.workflows.report_figures import PALETTE, REFERENCE_GREY, page_colours
from pear.workflows.report_runs import find_runs
from pear.workflows.report_stats import grid, summary, table_grid

from test_report import make_run


@pytest.fixture()
def runs(tmp_path):
    root = tmp_path / "runs"
    for seed, v in enumerate([0.2, 0.4, 0.9]):
        make_run(root, "pick", "pear-irl", seed, [0.1, v])
    for seed, v in enumerate([0.5, 0.7]):
        make_run(root, "pick", "pear-bc", seed, [0.1, v])
    make_run(root, "pick", "bc", 0, [0.1, 0.3])
    make_run(root, "maze", "pear-irl", 0, [0.1, 0.6])
    make_run(root, "maze", "pear-bc", 0, [0.1, 0.5])
    return root


def test_grid_cells_are_the_hand_computed_ones(runs):
    g = grid(summary(find_runs([runs])))
    assert g["algos"] == ["pear-irl", "pear-bc", "bc"] and g["envs"] == ["maze", "pick"]
    assert g["names"] == {"pear-irl": "PEAR-IRL · one segment", "pear-bc": "PEAR-BC · one segment", "bc": "BC"}
    irl, bc_ = g["cells"][("pick", "pear-irl")], g["cells"][("pick", "bc")]
    assert irl["mean"] == pytest.approx(0.5) and (irl["min"], irl["max"], irl["n"]) == (0.2, 0.9, 3)
    assert irl["diff"] == pytest.approx(0.5 - 0.92) and bc_["diff"] is None  # the paper has no plain BC on pick
    # bold only with three seeds: pear-bc's higher mean (0.6) over two seeds is grey, never bold; pear-irl, the
    # only three-seed cell of pick, is its best; on the maze no cell has three seeds, so none is bold
    assert irl["best"] and not g["cells"][("pick", "pear-bc")]["best"] and g["cells"][("pick", "pear-bc")]["few"]
    assert not any(g["cells"][("maze", a)]["best"] for a in ("pear-irl", "pear-bc"))
    # one average per method over the paper's envs it ran (two or more): bc ran on pick only, so it has none
    assert g["average"] == {"pear-irl": {"mean": pytest.approx(0.55), "envs": ["maze", "pick"]},
                            "pear-bc": {"mean": pytest.approx(0.55), "envs": ["maze", "pick"]}}
    md = table_grid(summary(find_runs([runs])))
    assert "| pick | **0.50** [0.20, 0.90] ×3 (0.92); 1.0 subgoals/demo |" in md or "| pick | **0.50** [" in md
    assert "| _0.30 ×1_ |" in md and "| _0.60, range 0.50–0.70, ×2_ (0.16) |" in md
    assert "| average | 0.55 | 0.55 | – |" in md and "Average over the paper's envs at their current versions: maze, pick" in md


def test_bold_is_the_best_mean_and_every_interval_that_overlaps_it(tmp_path):
    """Three seeds each: the best mean is bold, a cell whose bootstrap CI overlaps it too, a cell far below not."""
    for algo, finals in (("pear-irl", [0.7, 0.8, 0.9]), ("pear-bc", [0.6, 0.75, 0.85]), ("bc", [0.1, 0.15, 0.2])):
        for seed, v in enumerate(finals):
            make_run(tmp_path, "pick", algo, seed, [0.0, v])
    g = grid(summary(find_runs([tmp_path])))
    best = {a: g["cells"][("pick", a)]["best"] for a in g["algos"]}
    assert best == {"pear-irl": True, "pear-bc": True, "bc": False}


def test_older_versions_are_apart_from_the_average_and_a_current_env_without_runs_is_a_dash(tmp_path):
    """A run recorded on an env id that is no longer the short name's version is that version's row: outside
    the average, which names its envs; the headline table lists every current env, – where none ran."""
    from pear.envs import REGISTRY
    from pear.workflows.report_runs import paper_envs
    from pear.workflows.report_stats import table_headline

    older = next((n for n in REGISTRY if n not in paper_envs() and n.split("-v")[0] in paper_envs()), None)
    if older is None:
        pytest.skip("this install registers no older version of a paper env")
    for seed in range(3):
        make_run(tmp_path, "pick", "pear-irl", seed, [0.0, 0.5])
        make_run(tmp_path, "bin", "pear-irl", seed, [0.0, 0.7])
        make_run(tmp_path, older, "pear-irl", seed, [0.0, 0.0])
        (tmp_path / f"{older}-pear-irl-s{seed}" / "env.json").write_text(
            json.dumps({"env": older, "env_id": REGISTRY[older].env_id, "env_kwargs": {}}))
    rows = summary(find_runs([tmp_path]))
    g = grid(rows)
    assert g["others"] == [older] and g["average"]["pear-irl"] == {"mean": pytest.approx(0.6), "envs": ["pick", "bin"]}
    head = table_headline(rows).splitlines()
    missing = [e for e in paper_envs() if e not in ("pick", "bin")]
    assert all(f"| {e} | – | – | – |" in head for e in missing)
    assert any(line.startswith(f"| {older} | **0.00**") for line in head)
    assert "| average | 0.60 |" in "\n".join(head)


def test_a_config_and_seed_count_once_and_the_repeat_is_named(runs):
    """A second folder of the same config and seed (an ablation whose value is the preset's) is no seed."""
    shutil.copytree(runs / "pick-pear-irl-s0", runs / "pick-pear-irl-again-s0")
    row = next(r for r in summary(find_runs([runs])) if (r["env"], r["algo"]) == ("pick", "pear-irl"))
    assert row["n"] == 3 and row["seeds"] == [0, 1, 2] and row["mean"] == pytest.approx(0.5)
    assert row["repeats"] == [str(runs / "pick-pear-irl-s0")]  # folders in name order: "-again-" counts first
    # IQM and its interval only with three seeds: pear-bc (2) has none, and one seed is x1, not a range
    rows = {(r["env"], r["algo"]): r for r in summary(find_runs([runs]))}
    assert rows[("pick", "pear-bc")]["iqm"] is None and rows[("pick", "pear-irl")]["iqm"] is not None
    assert "0.30 ×1" in table_grid(list(rows.values()))


def test_one_colour_per_method_name_on_a_page():
    """PALETTE's names keep their colour on every page; the others get one each, never twice, never the grey."""
    a = page_colours(["PEAR-BC · one segment", "PEAR-IRL · one segment", "BC"])
    b = page_colours(["BC", "HAC", "PEAR-IRL · one segment · psi=0.1", "PEAR-IRL · one segment"])
    assert a["PEAR-IRL · one segment"] == b["PEAR-IRL · one segment"] == PALETTE["PEAR-IRL · one segment"]
    assert a["BC"] == b["BC"]
    many = page_colours([f"PEAR-IRL · one segment · psi={k}" for k in range(60)] + list(PALETTE))
    assert len(set(many.values())) == len(many) and REFERENCE_GREY not in many.values()


def test_every_figure_draws_and_its_text_does_not_overlap(runs, tmp_path, monkeypatch):
    """Every figure a report saves: each visible axes draws data, no two texts (titles, axis and tick labels,
    legend entries) overlap, no legend covers an axes (matplotlib's own extents at save time), and a method
    name has one colour in all of them: small multiples, ablations, one-point series, rliable's figures."""
    from matplotlib.colors import to_hex
    from matplotlib.figure import Figure

    seen: dict[str, set[str]] = {}
    save = Figure.savefig

    def texts(fig):
        out = list(fig.texts) + [t for t in [fig._suptitle] if t is not None and t not in fig.texts]
        for ax in fig.axes:
            if not ax.get_visible() or not ax.axison:
                continue
            out += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
            # the tick labels drawn: those inside the view (matplotlib keeps others, undrawn)
            (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
            out += [t for t in ax.get_xticklabels() if x0 <= t.get_position()[0] <= x1]
            out += [t for t in ax.get_yticklabels() if y0 <= t.get_position()[1] <= y1]
            if ax.get_legend():
                out += ax.get_legend().get_texts()
        for lg in fig.legends:
            out += lg.get_texts()
        return [t for t in out if t.get_visible() and t.get_text().strip()]

    def checked(fig, path, *args, **kwargs):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        for ax in fig.axes:
            if ax.get_visible() and ax.axison:
                drawn = [ln for ln in ax.get_lines() if len(ln.get_xdata())] + ax.collections + ax.patches + ax.images
                assert drawn, f"{path}: an empty axes ({ax.get_title()!r})"
        boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts(fig)]
        for i, (a, box_a) in enumerate(boxes):
            for b, box_b in boxes[i + 1:]:
                assert not box_a.overlaps(box_b), f"{path}: {a!r} overlaps {b!r}"
        for lg in [fig.legends and fig.legends[0]] + [ax.get_legend() for ax in fig.axes]:
            if lg:
                for ax in fig.axes:
                    assert not lg.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer)), \
                        f"{path}: a legend covers an axes"
        for ax in fig.axes:
            for line in ax.get_lines():
                label = line.get_label()
                if " (n=" in label:
                    seen.setdefault(label.split(" (n=")[0].removesuffix(" (base)"), set()).add(to_hex(line.get_color()))
        return save(fig, path, *args, **kwargs)

    # seven variants of pear-irl on pick: an ablation figure, and more curves than one axis holds (small multiples)
    for k, psi in enumerate([0.001, 0.002, 0.01, 0.02, 0.1, 0.2, 0.5]):
        make_run(runs / "psi", "pick", "pear-irl", 0, [0.1, k / 10])
        cfg_file = runs / "psi" / "pick-pear-irl-s0" / "config.json"
        cfg = json.loads(cfg_file.read_text())
        cfg["imitation"]["psi"] = psi
        cfg_file.write_text(json.dumps(cfg))
        (runs / "psi" / "pick-pear-irl-s0").rename(runs / "psi" / f"psi{k}")
    for env in ("pick", "bin"):  # three seeds on two envs: rliable's interval and profile figures
        for seed in range(3):
            make_run(runs / "over", env, "pear-bc", 10 + seed, [0.1, 0.3 + 0.2 * seed])
            if env == "bin":
                make_run(runs / "over", env, "pear-irl", 10 + seed, [0.2, 0.1 * seed])
    for seed in (10, 11, 12):  # and pick's pear-irl, so that both have three seeds on both envs
        make_run(runs / "over2", "pick", "pear-irl", seed, [0.1, 0.5])
    # a one-point series (D_g built once, logged at step 0) draws a marker
    d = runs / "pick-bc-s0"
    rows = [json.loads(line) for line in (d / "metrics.jsonl").read_text().splitlines()]
    rows[0]["relabel"] = [{"env_steps": 0, "subgoals_mean": 1.0, "segment_mean": 49.0, "subgoals_min": 1,
                           "subgoals_max": 1, "ended_threshold": 0.0, "demo0_subgoals": [20, 48]}]
    (d / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    t = [i / 48 for i in range(49)]  # and demo 0's segments
    (d / "demo0.json").write_text(json.dumps({"achieved_goal": [[x, x * x, 0.4] for x in t], "desired_goal": [1, 1, 0.4]}))
    monkeypatch.setattr(Figure, "savefig", checked)
    figures = build_report([runs], tmp_path / "rep")["figures"]
    names = {f.rsplit("/", 1)[-1] for f in figures}
    assert {"ablation_pick_pear-irl_psi.png", "aggregate_intervals.png", "performance_profiles.png",
            "relabel_subgoals_mean_pick.png", "demo_segments_pick_bc_s0.png"} <= names
    assert all(len(colours) == 1 for colours in seen.values()), seen
    assert seen["PEAR-IRL · one segment"] == {PALETTE["PEAR-IRL · one segment"]}


def test_the_page_loads_nothing_from_the_network_and_has_its_contents(runs, tmp_path):
    page = (build_report([runs], tmp_path / "rep")["page"])
    html = open(page).read()
    for attr in re.findall(r'(?:src|href)="([^"]*)"', html):
        assert not re.match(r"[a-z]+://", attr) and not attr.startswith("//"), attr
        if not attr.startswith("#"):
            assert (tmp_path / "rep" / attr).is_file(), attr
    assert "<script" not in html and "@import" not in html and "url(" not in html
    anchors = set(re.findall(r'id="([^"]+)"', html))
    assert {f[1:] for f in re.findall(r'href="(#[^"]+)"', html)} <= anchors
    assert {"grid", "env-pick", "env-maze", "runs"} <= anchors
    data = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert [(p["x"], p["y"]) for p in data["probability_of_improvement"]] == []  # two seeds at most beside pear-irl's 3


def test_the_catalogue_links_every_report_with_a_line(runs, tmp_path, capsys):
    from pear_cli.app import run as cli

    for name in ("first", "second"):
        assert cli(["report", str(runs), "--out", str(tmp_path / "reports" / name), "--catalogue"]) == 0
    html = (tmp_path / "reports" / "index.html").read_text()
    assert 'href="first/index.html"' in html and 'href="second/index.html"' in html
    # only three-seed cells can be best: on pick pear-irl (0.50 ×3) beats pear-bc (0.60 ×2); the maze has none
    assert '<span class="env">pick</span> PEAR-IRL · one segment 0.50<br>' in html
    assert '<span class="env">maze</span>' not in html
