"""The report as a reader sees it: the env × method grid's cells, a config and seed counted once, one colour
per method in every figure, legends outside the axes, and pages that load nothing from the network."""

from __future__ import annotations

import json
import re
import shutil

import pytest

from pear.workflows.report import build_report
from pear.workflows.report_figures import BASE_COLOURS, axis_colours, method_colour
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
    irl, bc_ = g["cells"][("pick", "pear-irl")], g["cells"][("pick", "bc")]
    assert irl["mean"] == pytest.approx(0.5) and (irl["min"], irl["max"], irl["n"]) == (0.2, 0.9, 3)
    assert irl["diff"] == pytest.approx(0.5 - 0.92) and bc_["diff"] is None  # the paper has no plain BC on pick
    # best on pick: pear-bc (mean 0.6, 0.5-0.7); pear-irl's 0.2-0.9 overlaps it, bc's 0.3 does not
    assert g["cells"][("pick", "pear-bc")]["best"] and irl["best"] and not bc_["best"]
    assert g["cells"][("maze", "pear-irl")]["best"] and not g["cells"][("maze", "pear-bc")]["best"]
    # the average over the envs every method run on more than one env ran: bc ran on pick only, so it has
    # none and does not shrink the others' to pick
    assert g["average"] == {"envs": ["maze", "pick"], "mean": {"pear-irl": pytest.approx(0.55),
                                                               "pear-bc": pytest.approx(0.55), "bc": None}}
    md = table_grid(summary(find_runs([runs])))
    assert "| pick | **0.50 (0.20–0.90) ×3; paper 0.92 (-0.42)** |" in md and "| 0.30 ×1 |" in md
    assert md.strip().endswith("| average (maze, pick) | 0.55 | 0.55 | – |")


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


def test_one_colour_per_method_in_every_figure():
    assert method_colour("pear-irl") == BASE_COLOURS["pear-irl"] != BASE_COLOURS["pear-bc"]
    a = axis_colours(["pear-bc", "pear-irl", "bc"])
    b = axis_colours(["bc", "hac", "pear-irl+psi=0.1", "pear-irl"])
    assert a["pear-irl"] == b["pear-irl"] and a["bc"] == b["bc"]
    # variants: a colour of their own, none shared on one axis, none a paper method's
    many = axis_colours([f"pear-irl+psi={k}" for k in range(12)] + ["pear-irl"])
    assert len(set(many.values())) == 13 and not set(many.values()) - {many["pear-irl"]} & set(BASE_COLOURS.values())
    assert method_colour("pear-irl+psi=0.1") == method_colour("pear-irl+psi=0.1")


def test_figures_keep_colours_and_legends_sit_outside_the_axes(runs, tmp_path, monkeypatch):
    """Every saved figure: no legend's box meets an axes' box (matplotlib's own extents), and pear-irl's line
    is the same colour in each."""
    from matplotlib.colors import to_hex
    from matplotlib.figure import Figure

    seen: list[tuple[str, list[str]]] = []
    save = Figure.savefig

    def checked(fig, path, *args, **kwargs):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        legends = [lg for lg in [fig.legends and fig.legends[0]] + [ax.get_legend() for ax in fig.axes] if lg]
        for lg in legends:
            box = lg.get_window_extent(renderer)
            for ax in fig.axes:
                assert not box.overlaps(ax.get_window_extent(renderer)), f"{path}: a legend covers an axes"
        colours = [to_hex(line.get_color()) for ax in fig.axes for line in ax.get_lines()
                   if line.get_label().startswith("pear-irl (n=")]
        seen.append((str(path), colours))
        return save(fig, path, *args, **kwargs)

    # seven variants of pear-irl on pick: an ablation figure, and more curves than one axis holds (small multiples)
    for k, psi in enumerate([0.001, 0.002, 0.01, 0.02, 0.1, 0.2, 0.5]):
        make_run(runs / "psi", "pick", "pear-irl", 0, [0.1, k / 10])
        cfg_file = runs / "psi" / "pick-pear-irl-s0" / "config.json"
        cfg = json.loads(cfg_file.read_text())
        cfg["imitation"]["psi"] = psi
        cfg_file.write_text(json.dumps(cfg))
        (runs / "psi" / "pick-pear-irl-s0").rename(runs / "psi" / f"psi{k}")
    monkeypatch.setattr(Figure, "savefig", checked)
    figures = build_report([runs], tmp_path / "rep")["figures"]
    assert any("ablation_pick_pear-irl_psi" in f for f in figures)
    irl = {c for _, colours in seen for c in colours}
    assert len(seen) >= 5 and irl == {BASE_COLOURS["pear-irl"]}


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
    assert "best mean test success: maze pear-irl 0.60, pick pear-bc 0.60" in html
