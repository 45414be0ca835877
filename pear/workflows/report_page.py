"""``index.html`` of a report: one self-contained page (images beside it, no network) with the tables,
every figure with its caption, the subgoal pictures and, for every run, where it came from."""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path
from typing import Any, Sequence

import jinja2
from markupsafe import Markup, escape

from pear.workflows.report_runs import Run, cpu_seconds, paper_order

_TEMPLATE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1400px; padding: 0 18px 40px; color: #222; box-sizing: border-box; }
h1 { font-size: 1.5em; margin: 18px 0 4px; } h2 { font-size: 1.2em; margin-top: 28px; border-bottom: 1px solid #ddd; }
h3 { font-size: 1.05em; margin: 14px 0 4px; }
table { border-collapse: collapse; font-size: 13px; margin: 8px 0; } th, td { padding: 3px 7px; border-bottom: 1px solid #eee; vertical-align: top; }
th { text-align: left; background: #f6f6f6; font-weight: 600; } td.n { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
table.grid { font-size: 12.5px; } table.grid td { font-variant-numeric: tabular-nums; white-space: normal; overflow-wrap: normal; }
table.grid th { font-size: 12px; white-space: normal; min-width: 6em; max-width: 10em; } table.grid td.name { white-space: normal; min-width: 5em; max-width: 16em; }
table.grid td b { color: #000; } .sub { display: block; font-size: 11px; color: #666; } .few, .few .sub { color: #9a9a9a; }
tr.part td { background: #fafafa; color: #555; font-size: 12px; font-style: italic; }
.figs { display: grid; grid-template-columns: repeat(2, minmax(0, 1fr)); gap: 10px 22px; align-items: start; }
.figs.one { grid-template-columns: minmax(0, 1fr); } .figs figure.wide { grid-column: 1 / -1; }
figure { margin: 6px 0 12px; min-width: 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 12.5px; color: #444; } h3, figcaption, td { overflow-wrap: anywhere; } th { overflow-wrap: break-word; } .ablation { min-width: 0; } .ablation table { font-size: 12.5px; }
.muted { color: #666; } code { font-size: 12px; word-break: break-all; } details { margin: 6px 0; } .scroll { overflow-x: auto; max-width: 100%; }
nav ul { columns: 3; font-size: 13.5px; margin: 6px 0; } .flag { color: #a33; }
.swatch { display: inline-block; width: 10px; height: 10px; border-radius: 2px; margin-right: 5px; vertical-align: baseline; }
</style></head><body>
<h1 id="top">{{ title }}</h1>
<p class="muted">{{ runs|length }} runs, {{ envs|length }} env(s): {{ envs|join(", ") }}. Built {{ built }}.
Success is the share of configurations whose final achieved goal is within the env's &delta; of the goal,
with the deterministic actor; test configurations are held out from the demos and training.</p>
<nav><ul>
<li><a href="#grid">Final test success</a></li>
{% if aggregates or improvement %}<li><a href="#over-envs">Over the paper's environments</a></li>{% endif %}
{% for section in sections %}<li><a href="#env-{{ section.anchor }}">Figures: {{ section.name }}</a></li>{% endfor %}
{% if overall %}<li><a href="#figures-all">Figures over environments</a></li>{% endif %}
{% if ablations %}<li><a href="#ablations">Ablations</a></li>{% endif %}
{% if pictures %}<li><a href="#subgoals">Subgoal pictures</a></li>{% endif %}
<li><a href="#per-method">Per method and env, in full</a></li>
<li><a href="#runs">Runs and where they came from</a></li>
</ul></nav>
{% macro swatch(name) %}<span class="swatch" style="background: {{ colours[name] }}"></span>{% endmacro %}
{% macro value(c) -%}
{% if c.best %}<b>{{ "%.2f"|format(c.mean) }}</b>{% else %}{{ "%.2f"|format(c.mean) }}{% endif %} &times;{{ c.n }}
{%- if c.mean_ci95 %}<span class="sub">[{{ "%.2f"|format(c.mean_ci95[0]) }}, {{ "%.2f"|format(c.mean_ci95[1]) }}]</span>
{%- elif c.n > 1 %}<span class="sub">range {{ "%.2f"|format(c.min) }}&ndash;{{ "%.2f"|format(c.max) }}</span>{% endif %}
{%- endmacro %}
{% macro cell(c) -%}
{%- if c -%}
{{ value(c) }}
{%- if c.repeats %} <span class="flag" title="{{ c.repeats|join(', ') }}">+{{ c.repeats|length }} repeat</span>{% endif %}
{%- if c.paper is not none %}<span class="sub">(paper {{ "%.2f"|format(c.paper) }}{% if c.paper_protocol == "train" %}&dagger;{% endif %}, {{ "%+.2f"|format(c.diff) }})</span>{% endif %}
{%- if c.subgoals_per_demo is not none %}<span class="sub">{{ "%.1f"|format(c.subgoals_per_demo) }} subgoals/demo</span>{% endif %}
{%- else %}&ndash;{% endif %}
{%- endmacro %}
{% macro average(a) -%}
{%- if grid.average.get(a) %}{{ "%.2f"|format(grid.average[a].mean) }}{% if grid.average[a].envs != grid.covered %}<span class="sub">{{ grid.average[a].envs|join(", ") }}</span>{% endif %}{% else %}&ndash;{% endif %}
{%- endmacro %}

<h2 id="grid">Final test success</h2>
{% if layout == "columns" %}<div class="scroll"><table class="grid">
<tr><th>env</th>{% for a in grid.algos %}<th>{{ swatch(grid.names[a]) }}{{ grid.names[a] }}</th>{% endfor %}</tr>
{% for env in grid.current %}<tr><td class="name">{{ env|breakable }}</td>{% for a in grid.algos %}<td class="{{ 'few' if grid.cells.get((env, a)) and grid.cells[(env, a)].few }}">{{ cell(grid.cells.get((env, a))) }}</td>{% endfor %}</tr>
{% endfor %}
{% if grid.average %}<tr><td class="name">average<span class="sub">{{ grid.covered|join(", ") }}</span></td>{% for a in grid.algos %}<td>{{ average(a) }}</td>{% endfor %}</tr>{% endif %}
{% if grid.others %}<tr class="part"><td colspan="{{ grid.algos|length + 1 }}">older versions and env variants, not in the average</td></tr>
{% for env in grid.others %}<tr><td class="name">{{ env|breakable }}</td>{% for a in grid.algos %}<td class="{{ 'few' if grid.cells.get((env, a)) and grid.cells[(env, a)].few }}">{{ cell(grid.cells.get((env, a))) }}</td>{% endfor %}</tr>
{% endfor %}{% endif %}
</table></div>
{% elif layout == "rows" %}<div class="scroll"><table class="grid">
<tr><th>method</th>{% for env in grid.current %}<th>{{ env|breakable }}</th>{% endfor %}{% if grid.average %}<th>average<span class="sub">{{ grid.covered|join(", ") }}</span></th>{% endif %}{% for env in grid.others %}<th>{{ env|breakable }}<span class="sub">older version or variant</span></th>{% endfor %}</tr>
{% for a in grid.algos %}<tr><td class="name">{{ swatch(grid.names[a]) }}{{ grid.names[a] }}</td>{% for env in grid.current %}<td class="{{ 'few' if grid.cells.get((env, a)) and grid.cells[(env, a)].few }}">{{ cell(grid.cells.get((env, a))) }}</td>{% endfor %}{% if grid.average %}<td>{{ average(a) }}</td>{% endif %}{% for env in grid.others %}<td class="{{ 'few' if grid.cells.get((env, a)) and grid.cells[(env, a)].few }}">{{ cell(grid.cells.get((env, a))) }}</td>{% endfor %}</tr>
{% endfor %}</table></div>
{% else %}<p class="muted">{{ grid.algos|length }} methods: one table per env, each method's mean and its difference
(&Delta;) from the env's reference method, the best first.</p>
<div class="figs">{% for t in ranked %}<div><h3>{{ t.env }}</h3><table>
<tr><th>method</th><th>test success</th><th>&Delta; from {{ t.reference }}</th></tr>
{% for c in t.cells %}<tr class="{{ 'few' if c.few }}"><td>{{ swatch(c.method) }}{{ c.method }}</td><td class="n">{{ cell(c) }}</td><td class="n">{{ "–" if c.delta is none else "%+.2f"|format(c.delta) }}</td></tr>
{% endfor %}</table></div>{% endfor %}</div>
{% endif %}
<p class="muted">Each cell: mean final test success over seeds, &times;n the seeds, below it the 95% bootstrap
confidence interval of the mean [low, high] from three seeds on, else the range over seeds; in grey: fewer than
three seeds. Bold: the env's best mean among cells with three seeds or more, and every such cell whose interval
overlaps the best one's. In parentheses {{ paper_note }}, and our difference to it; where the runs logged
it, the mean subgoals per demo of their last re-population of D_g. {{ average_note }}; one average per
method, everywhere on this page. A config and seed is counted once: a second run of it (same config, another
folder) is marked as a repeat and left out.</p>

{% if aggregates or improvement %}<h2 id="over-envs">Over the paper's environments</h2>
{% if aggregates %}<table>
<tr><th>method</th><th>envs</th><th>average</th><th>seeds on all of them</th><th>IQM [95% CI]</th></tr>
{% for a in aggregates %}<tr><td>{{ swatch(a.method) }}{{ a.method }}</td><td>{{ a.envs|length }}: {{ a.envs|join(", ") }}</td>
<td class="n">{{ "%.2f"|format(a.mean) }}</td><td class="n">{{ a.seeds|length }}</td>
<td class="n">{% if a.iqm is not none %}{{ "%.2f"|format(a.iqm) }} [{{ "%.2f"|format(a.iqm_ci95[0]) }}, {{ "%.2f"|format(a.iqm_ci95[1]) }}]{% else %}fewer than 3 seeds: none{% endif %}</td></tr>
{% endfor %}</table>
<p class="muted">Average: the grid's (the mean of the env means). IQM over every (seed, env) final score on the
seeds all the method's envs have, with rliable's stratified-bootstrap 95% CI, only with three such seeds or more.
Methods on different env sets are not ranked against each other: compare rows with the same envs.</p>{% endif %}
{% if improvement %}<h3>Probability of improvement</h3><table>
<tr><th>X</th><th>Y</th><th>envs</th><th>seeds (X, Y)</th><th>P(X &gt; Y) [95% CI]</th></tr>
{% for p in improvement %}<tr><td>{{ names[p.x] }}</td><td>{{ names[p.y] }}</td><td>{{ p.envs|join(", ") }}</td><td class="n">{{ p.seeds_x }}, {{ p.seeds_y }}</td>
<td class="n">{{ "%.2f"|format(p.probability) }} [{{ "%.2f"|format(p.ci95[0]) }}, {{ "%.2f"|format(p.ci95[1]) }}]</td></tr>
{% endfor %}</table>
<p class="muted">rliable's probability that a run of X beats a run of Y on a random env, over the paper's envs where
both have three seeds or more, with a stratified-bootstrap 95% CI; above 0.5 X tends to win.</p>{% endif %}{% endif %}

{% for section in sections %}<h2 id="env-{{ section.anchor }}">Figures: {{ section.name }}</h2>
<div class="figs">{% for f in section.figures %}<figure class="{{ 'wide' if f.wide }}"><a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}"></a><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}</div><p><a href="#top">top</a></p>
{% endfor %}
{% if overall %}<h2 id="figures-all">Figures over environments</h2>
<div class="figs">{% for f in overall %}<figure class="{{ 'wide' if f.wide }}"><a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}"></a><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}</div>{% endif %}
{% if ablations %}<h2 id="ablations">Ablations</h2>
<p class="muted">One per factor: the base method and the runs that change that factor alone, with their mean
final test success, seeds and the difference &Delta; of the mean from the base's (bold and grey as in the grid:
here among the ablation's rows).</p>
<div class="figs">{% for a in ablations %}<div class="ablation"><h3>{{ a.env }} &middot; {{ a.base_method }}: {{ a.factor }}</h3>
<table><tr><th>{{ a.factor }}</th><th>method</th><th>test success</th><th>&Delta; from base</th></tr>
{% for r in a.rows %}<tr class="{{ 'few' if r.few }}"><td>{{ r.value }}{% if r.base and r.value != "base" %} (base){% endif %}</td><td>{{ swatch(r.method) }}{{ r.method }}</td><td class="n">{{ value(r) }}</td><td class="n">{{ "–" if r.delta is none else "%+.2f"|format(r.delta) }}</td></tr>
{% endfor %}</table>
<figure><a href="{{ a.src }}"><img src="{{ a.src }}" alt="{{ a.name }}"></a><figcaption>{{ a.caption }}</figcaption></figure></div>
{% endfor %}</div>{% endif %}
{% if pictures %}<h2 id="subgoals">Subgoal pictures</h2>
<div class="figs one">{% for f in pictures %}<figure><a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}"></a><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}</div>{% endif %}

<h2 id="per-method">Per method and env, in full</h2>
<details><summary>{{ rows|length }} rows: seeds, IQM, train success, env steps, minutes</summary><div class="scroll"><table>
<tr><th>env</th><th>method</th><th>seeds</th><th>test mean [95% CI] or range</th><th>IQM [95% CI]</th>
<th>train mean</th><th>paper</th><th>env steps</th><th>minutes per run (max)</th><th>CPU minutes</th></tr>
{% for r in rows %}<tr><td>{{ r.env }}</td><td>{{ r.method }}<span class="sub">{{ r.algo|breakable }}</span></td><td class="n">{{ r.seeds|join(", ") }}</td>
<td class="n">{{ spread(r) }}</td>
<td class="n">{% if r.iqm is not none %}{{ "%.2f"|format(r.iqm) }} [{{ "%.2f"|format(r.iqm_ci95[0]) }}, {{ "%.2f"|format(r.iqm_ci95[1]) }}]{% else %}&ndash;{% endif %}</td>
<td class="n">{{ num(r.train_mean) }}</td><td class="n">{{ num(r.paper) }}{% if r.paper is not none and r.paper_protocol == "train" %} &dagger;{% endif %}</td>
<td class="n">{{ "{:,}".format(r.env_steps) }}</td><td class="n">{{ num(r.wall_time_s / 60, "%.1f") }} ({{ num(r.wall_time_max_s / 60, "%.1f") }})</td>
<td class="n">{{ num(r.cpu_time_s / 60 if r.cpu_time_s is not none else none, "%.1f") }}</td></tr>
{% endfor %}</table></div>
<p class="muted">The second line of a method is its label: the algorithm and the config fields that differ
from its preset (what <code>--set</code> takes). Minutes: wall time of training and its evaluations; CPU minutes:
the trainer's and its evaluation processes' CPU time.</p></details>

<h2 id="runs">Runs and where they came from</h2>
<table><tr><th>machine</th><th>CPU, CPUs, torch threads</th><th>torch / mujoco / gymnasium / pear</th><th>runs</th></tr>
{% for m in machines %}<tr><td>{{ m.id }}</td><td>{{ m.machine }}</td><td>{{ m.versions }}</td><td class="n">{{ m.runs }}</td></tr>
{% endfor %}</table>
<details><summary>{{ run_rows|length }} runs: folder, scores, revision, machine</summary><div class="scroll"><table>
<tr><th>run</th><th>env</th><th>method</th><th>seed</th><th>test</th><th>train</th><th>env steps</th><th>minutes</th>
<th>revision</th><th>machine</th></tr>
{% for r in run_rows %}<tr><td><code>{{ r.path }}</code></td><td>{{ r.env }}</td><td>{{ r.method }}</td><td class="n">{{ r.seed }}</td>
<td class="n">{{ num(r.test) }}</td><td class="n">{{ num(r.train) }}</td><td class="n">{{ "{:,}".format(r.env_steps) }}</td>
<td class="n">{{ num(r.minutes, "%.1f") }}</td><td><code>{{ r.revision }}</code></td><td>{{ r.machine_id }}</td></tr>
{% endfor %}</table></div></details>
<details><summary>Commands of the runs</summary><div class="scroll"><table>
{% for r in run_rows %}<tr><td><code>{{ r.path }}</code></td><td><code>{{ r.command }}</code></td></tr>
{% endfor %}</table></div></details>
</body></html>
"""


def _num(v: float | None, fmt: str = "%.2f") -> str:
    return "–" if v is None else fmt % v


def _command(start: dict[str, Any]) -> str:
    """The command line of a start, with the interpreter's entry point shown as ``pear``."""
    argv = list(start.get("argv") or [])
    if argv and (argv[0].endswith("__main__.py") or Path(argv[0]).name == "pear"):
        argv[0] = "pear"
    return shlex.join(argv) if argv else "not recorded"


def run_row(run: Run, out_dir: Path) -> dict[str, Any]:
    """One line of the runs table: scores, and the revision, versions and machine of its first start."""
    last = run.rows[-1]
    first = run.provenance[0] if run.provenance else {}
    git, ver, mach = first.get("git") or {}, first.get("versions") or {}, first.get("machine") or {}
    revision = "not recorded"
    if git.get("revision"):
        revision = git["revision"][:10] + (" (dirty)" if git.get("dirty") else "")
    versions = " / ".join(str(ver.get(k, "?")) for k in ("torch", "mujoco", "gymnasium", "pear-hrl")) if ver else "not recorded"
    machine = (f"{mach.get('cpu', '?')}, {mach.get('cpus', '?')} CPUs, {mach.get('torch_threads', '?')} thread(s)"
               + (f", {mach['device']}" if mach.get("device") and mach["device"] != "cpu" else "")) if mach else "not recorded"
    cpu = cpu_seconds(run)
    return {"path": os.path.relpath(run.path, out_dir), "env": run.env, "algo": run.algo, "method": run.method, "seed": run.seed,
            "test": last.get("test_success"), "train": last.get("train_success"),
            "env_steps": int(last.get("env_steps", 0)), "minutes": (last.get("wall_time") or 0) / 60,
            "cpu_minutes": None if cpu is None else cpu / 60, "revision": revision, "versions": versions,
            "machine": machine, "command": "; ".join(_command(s) for s in run.provenance) or "not recorded"}


#: the most methods the grid gives a column each; with more, a method is a row and an env a column
MAX_GRID_COLUMNS = 8
#: the most methods the grid gives a row each; with more (or a grid mostly empty), one ranked table per env
MAX_GRID_ROWS = 16


#: a figure wider than this many pixels (small multiples) takes a row of the page to itself
WIDE_FIGURE = 900


def png_width(path: Path) -> int:
    """The width of a PNG in pixels, from its header (0 for a file that is not one)."""
    with open(path, "rb") as f:
        head = f.read(24)
    return int.from_bytes(head[16:20], "big") if head[:8] == b"\x89PNG\r\n\x1a\n" else 0


def _anchor(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "env"


def _breakable(label: str) -> Markup:
    """A long label that wraps at its '+' (``pear-irl+relabel=single``) instead of widening its column."""
    return Markup("<wbr>".join(str(escape(part)) for part in re.split(r"(?=[+])|(?<=,)", str(label))))


def layout(g: dict[str, Any]) -> str:
    """How the page shows its grid: "columns" (a method per column), "rows" (a method per row) or "ranked"
    (one table per env, best first: for many methods on one or two envs, or a grid mostly empty)."""
    filled = len(g["cells"]) / max(1, len(g["algos"]) * len(g["envs"]))
    if len(g["algos"]) <= MAX_GRID_COLUMNS:
        return "columns"
    return "rows" if len(g["algos"]) <= MAX_GRID_ROWS and len(g["envs"]) > 2 and filled >= 0.5 else "ranked"


def ranked_tables(g: dict[str, Any]) -> list[dict[str, Any]]:
    """Per env, its cells best mean first, each with its difference from the env's reference method
    (:func:`~pear.workflows.report_figures.reference_label`)."""
    from pear.workflows.report_figures import reference_label

    out = []
    for env in g["current"] + g["others"]:
        present = [a for a in g["algos"] if (env, a) in g["cells"]]
        ref = g["cells"][(env, reference_label(present))]
        cells = sorted((dict(g["cells"][(env, a)], delta=None if a == ref["algo"] else g["cells"][(env, a)]["mean"] - ref["mean"])
                        for a in present), key=lambda c: -c["mean"])
        out.append({"env": env, "reference": ref["method"], "cells": cells})
    return out


def write_page(path: Path, runs: Sequence[Run], rows: list[dict[str, Any]], aggregates: list[dict[str, Any]],
               figures: Sequence[tuple[str, Path, str]], ablations: Sequence[dict[str, Any]], colours: dict[str, str],
               pictures: Sequence[tuple[Path, str, dict[str, Any]]], *, title: str,
               run_paths_from: Path, improvement: Sequence[dict[str, Any]] = ()) -> Path:
    """Render the page into ``path``: the final-success grid first, then the aggregates, the figures by env
    (section "" is over all envs) two to a row, the ablations (a table and a figure each), subgoal pictures
    and the runs (collapsed); figures are linked by their names relative to its folder, run folders relative
    to ``run_paths_from`` (the folder the page ends up in); ``colours`` gives each method name's swatch."""
    import datetime as dt

    from pear.workflows.report_runs import PAPER_NOTE
    from pear.workflows.report_stats import MIN_SEEDS_CI, average_note, grid, spread

    out_dir = path.parent
    fig = lambda p, caption: {"src": os.path.relpath(p, out_dir), "name": Path(p).stem, "caption": caption,  # noqa: E731
                              "wide": png_width(Path(p)) > WIDE_FIGURE}
    by_env: dict[str, list[dict[str, Any]]] = {}
    for section, p, caption in figures:
        by_env.setdefault(section, []).append(fig(p, caption))
    envs = sorted((e for e in by_env if e), key=paper_order)
    sections = [{"name": e, "anchor": _anchor(e), "figures": by_env[e]} for e in envs]
    run_rows = [run_row(r, run_paths_from) for r in sorted(runs, key=lambda r: (r.env, r.algo, r.seed))]
    machines: dict[tuple[str, str], dict[str, Any]] = {}
    for r in run_rows:
        m = machines.setdefault((r["machine"], r["versions"]), {"id": f"M{len(machines) + 1}", "machine": r["machine"],
                                                                "versions": r["versions"], "runs": 0})
        m["runs"] += 1
        r["machine_id"] = m["id"]
    abl = []
    for a in ablations:
        rows_ = [dict(r, few=r["n"] < MIN_SEEDS_CI) for r in a["rows"]]
        ranked = [r for r in rows_ if not r["few"]]
        top = max(ranked, key=lambda r: r["mean"]) if ranked else None
        for r in rows_:
            r["best"] = top is not None and not r["few"] and (r is top or (
                r["mean_ci95"][0] <= top["mean_ci95"][1] and top["mean_ci95"][0] <= r["mean_ci95"][1]))
        abl.append({**fig(a["path"], a["caption"]), **a, "rows": rows_})
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    env.filters["breakable"] = _breakable
    g = grid(rows)
    html = env.from_string(_TEMPLATE).render(
        title=f"PEAR report: {title}", runs=runs, envs=sorted({r.env for r in runs}, key=paper_order),
        built=dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), rows=rows, aggregates=aggregates,
        grid=g, layout=layout(g), ranked=ranked_tables(g) if layout(g) == "ranked" else [], names=g["names"],
        colours=colours, paper_note=PAPER_NOTE, average_note=average_note(g), improvement=list(improvement),
        sections=sections, overall=by_env.get("", []), ablations=abl,
        pictures=[fig(p, f"{c} Run {meta['run']}, {meta['split']} configuration {meta['index']}.")
                  for p, c, meta in pictures],
        run_rows=run_rows, machines=list(machines.values()), num=_num, spread=spread)
    path.write_text(html)
    return path


_CATALOGUE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>PEAR reports</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1400px; padding: 0 18px 40px; color: #222; }
table { border-collapse: collapse; font-size: 14px; } th, td { padding: 4px 10px; border-bottom: 1px solid #eee; text-align: left; vertical-align: top; }
th { background: #f6f6f6; } .muted { color: #777; } td:first-child { white-space: nowrap; }
td.n { text-align: right; } .env { display: inline-block; min-width: 7em; color: #555; }
</style></head><body>
<h1>PEAR reports</h1>
<p class="muted">Each report is one page over run folders: the env &times; method grid of final held-out success,
curves over training, aggregates and where every run came from. Built {{ built }}.</p>
<table><tr><th>report</th><th>runs</th><th>envs</th><th>methods</th><th>best mean test success per env, among methods with {{ min_seeds }} seeds or more</th></tr>
{% for r in reports %}<tr><td><a href="{{ r.href }}">{{ r.name }}</a></td><td class="n">{{ r.runs }}</td><td class="n">{{ r.envs }}</td><td class="n">{{ r.methods }}</td>
<td>{% for b in r.best %}<span class="env">{{ b.env }}</span> {{ b.method }} {{ "%.2f"|format(b.mean) }}<br>{% else %}none{% endfor %}</td></tr>
{% endfor %}</table>
<p class="muted">A method with fewer seeds is never named best here, however high its mean: its page shows it, in grey.</p></body></html>
"""


def write_catalogue(folder: Path) -> Path:
    """``folder/index.html``: a link to every report in ``folder`` (a subfolder with index.html and
    summary.json) with its runs, envs and methods, and per env the best mean test success among methods with
    three seeds or more (a one-seed winner is no winner)."""
    import datetime as dt
    import json

    from pear.workflows.report_stats import MIN_SEEDS_CI

    reports = []
    for sub in sorted(p for p in folder.iterdir() if (p / "index.html").is_file() and (p / "summary.json").is_file()):
        rows = json.loads((sub / "summary.json").read_text()).get("rows", [])
        envs = sorted({r["env"] for r in rows}, key=paper_order)
        best = [{"env": e, "method": b.get("method", b["algo"]), "mean": b["mean"]} for e in envs
                if (ranked := [r for r in rows if r["env"] == e and r["n"] >= MIN_SEEDS_CI])
                for b in [max(ranked, key=lambda r: r["mean"])]]
        reports.append({"name": sub.name, "href": f"{sub.name}/index.html", "best": best, "envs": len(envs),
                        "methods": len({r["algo"] for r in rows}),
                        "runs": sum(r["n"] + len(r.get("repeats", [])) for r in rows)})
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    path = folder / "index.html"
    path.write_text(env.from_string(_CATALOGUE).render(
        reports=reports, min_seeds=MIN_SEEDS_CI, built=dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")))
    return path
