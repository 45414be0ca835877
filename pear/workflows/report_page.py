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
from pear.workflows.report_stats import grid

_TEMPLATE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1400px; padding: 0 18px 40px; color: #222; }
h1 { font-size: 1.5em; margin: 18px 0 4px; } h2 { font-size: 1.2em; margin-top: 28px; border-bottom: 1px solid #ddd; }
h3 { font-size: 1.05em; margin-top: 18px; }
table { border-collapse: collapse; font-size: 13px; margin: 8px 0; } th, td { padding: 3px 8px; border-bottom: 1px solid #eee; vertical-align: top; }
th { text-align: left; background: #f6f6f6; position: sticky; top: 0; } td.n { text-align: right; font-variant-numeric: tabular-nums; }
table.grid td { font-variant-numeric: tabular-nums; white-space: nowrap; } table.grid th { font-size: 12px; white-space: normal; max-width: 11em; }
table.grid td b { color: #000; } .sub { display: block; font-size: 11.5px; color: #666; }
figure { display: inline-block; vertical-align: top; margin: 8px 12px 16px 0; max-width: 100%; }
figure img { max-width: 100%; border: 1px solid #eee; } figcaption { font-size: 12.5px; color: #444; max-width: 680px; }
.muted { color: #777; } code { font-size: 12px; } details { margin: 6px 0; } .scroll { overflow-x: auto; }
nav ul { columns: 3; font-size: 13.5px; margin: 6px 0; } .flag { color: #a33; }
</style></head><body>
<h1 id="top">{{ title }}</h1>
<p class="muted">{{ runs|length }} runs, {{ envs|length }} env(s): {{ envs|join(", ") }}. Built {{ built }}.
Success is the share of configurations whose final achieved goal is within the env's &delta; of the goal,
with the deterministic actor; test configurations are held out from the demos and training.</p>
<nav><ul>
<li><a href="#grid">Final test success: env &times; method</a></li>
{% if aggregates or improvement %}<li><a href="#over-envs">Over all environments</a></li>{% endif %}
{% for section in sections %}<li><a href="#env-{{ section.anchor }}">Figures: {{ section.name }}</a></li>{% endfor %}
{% if overall %}<li><a href="#figures-all">Figures over all environments</a></li>{% endif %}
{% if ablations %}<li><a href="#ablations">Ablations</a></li>{% endif %}
{% if pictures %}<li><a href="#subgoals">Subgoal pictures</a></li>{% endif %}
<li><a href="#per-method">Per method and env, in full</a></li>
<li><a href="#runs">Runs and where they came from</a></li>
</ul></nav>

<h2 id="grid">Final test success: env &times; method</h2>
{% macro cell(c) -%}
{%- if c -%}
{% if c.best %}<b>{% endif %}{{ "%.2f"|format(c.mean) }}{% if c.n > 1 %} ({{ "%.2f"|format(c.min) }}&ndash;{{ "%.2f"|format(c.max) }}){% endif %} &times;{{ c.n }}{% if c.best %}</b>{% endif %}
{%- if c.repeats %} <span class="flag" title="{{ c.repeats|join(', ') }}">+{{ c.repeats|length }} repeat</span>{% endif %}
{%- if c.paper is not none %}<span class="sub">paper {{ "%.2f"|format(c.paper) }}{% if c.paper_protocol == "train" %}&dagger;{% endif %} ({{ "%+.2f"|format(c.diff) }})</span>{% endif %}
{%- if c.subgoals_per_demo is not none %}<span class="sub">{{ "%.1f"|format(c.subgoals_per_demo) }} subgoals/demo</span>{% endif %}
{%- else %}&ndash;{% endif %}
{%- endmacro %}
<div class="scroll"><table class="grid">
{% if not transposed %}<tr><th>env</th>{% for a in grid.algos %}<th>{{ a|breakable }}</th>{% endfor %}</tr>
{% for env in grid.envs %}<tr><td>{{ env|breakable }}</td>{% for a in grid.algos %}<td>{{ cell(grid.cells.get((env, a))) }}</td>{% endfor %}</tr>
{% endfor %}
{% if grid.average %}<tr><td>average<span class="sub">{{ grid.average.envs|join(", ") }}</span></td>{% for a in grid.algos %}<td>{{ "–" if grid.average.mean[a] is none else "%.2f"|format(grid.average.mean[a]) }}</td>{% endfor %}</tr>{% endif %}
{% else %}<tr><th>method</th>{% for env in grid.envs %}<th>{{ env|breakable }}</th>{% endfor %}{% if grid.average %}<th>average<span class="sub">{{ grid.average.envs|join(", ") }}</span></th>{% endif %}</tr>
{% for a in grid.algos %}<tr><td>{{ a|breakable }}</td>{% for env in grid.envs %}<td>{{ cell(grid.cells.get((env, a))) }}</td>{% endfor %}{% if grid.average %}<td>{{ "–" if grid.average.mean[a] is none else "%.2f"|format(grid.average.mean[a]) }}</td>{% endif %}</tr>
{% endfor %}{% endif %}
</table></div>
<p class="muted">Each cell: mean final test success over seeds, (min&ndash;max) where there are two or more,
&times;n the number of seeds; bold where that range overlaps the best cell's of the env. Below it the paper's number
(read by eye from its curves, &plusmn;0.03; &dagger;: train success, the paper had no held-out rollouts there)
and our difference to it, and where the runs logged it, the mean subgoals per demo of their last
re-population of D_g. The average covers the envs every method run on more than one env ran. A config and seed is counted once:
a second run of it (same config, another folder) is marked as a repeat and left out.</p>

{% if aggregates or improvement %}<h2 id="over-envs">Over all environments</h2>
{% if aggregates %}<table>
<tr><th>method</th><th>envs</th><th>seeds</th><th>mean</th><th>IQM [95% CI]</th></tr>
{% for a in aggregates %}<tr><td>{{ a.algo|breakable }}</td><td>{{ a.envs|length }}: {{ a.envs|join(", ") }}</td><td class="n">{{ a.seeds|length }}</td>
<td class="n">{{ "%.2f"|format(a.mean) }}</td>
<td class="n">{% if a.iqm is not none %}{{ "%.2f"|format(a.iqm) }} [{{ "%.2f"|format(a.iqm_ci95[0]) }}, {{ "%.2f"|format(a.iqm_ci95[1]) }}]{% else %}&times;{{ a.seeds|length }}: no interval{% endif %}</td></tr>
{% endfor %}</table>
<p class="muted">Mean over every (seed, env) final score on the seeds all the method's envs have; IQM and
rliable's stratified-bootstrap 95% CI only with three seeds or more. Methods on different env sets are not
ranked against each other: compare rows with the same envs.</p>{% endif %}
{% if improvement %}<h3>Probability of improvement</h3><table>
<tr><th>P(X &gt; Y)</th><th>Y</th><th>envs</th><th>seeds (X, Y)</th><th>probability [95% CI]</th></tr>
{% for p in improvement %}<tr><td>{{ p.x }}</td><td>{{ p.y|breakable }}</td><td>{{ p.envs|join(", ") }}</td><td class="n">{{ p.seeds_x }}, {{ p.seeds_y }}</td>
<td class="n">{{ "%.2f"|format(p.probability) }} [{{ "%.2f"|format(p.ci95[0]) }}, {{ "%.2f"|format(p.ci95[1]) }}]</td></tr>
{% endfor %}</table>
<p class="muted">rliable's probability that a run of X beats a run of Y on a random env, over the envs where both
have three seeds or more, with a stratified-bootstrap 95% CI; above 0.5 X tends to win.</p>{% endif %}{% endif %}

{% for section in sections %}<h2 id="env-{{ section.anchor }}">Figures: {{ section.name }}</h2>
{% for f in section.figures %}<figure><a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}"></a><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}<p><a href="#top">top</a></p>
{% endfor %}
{% if overall %}<h2 id="figures-all">Figures over all environments</h2>
{% for f in overall %}<figure><a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}"></a><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}{% endif %}
{% if ablations %}<h2 id="ablations">Ablations</h2>
{% for f in ablations %}<figure><a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}"></a><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}{% endif %}
{% if pictures %}<h2 id="subgoals">Subgoal pictures</h2>
{% for f in pictures %}<figure><a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}"></a><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}{% endif %}

<h2 id="per-method">Per method and env, in full</h2>
<details><summary>{{ rows|length }} rows: seeds, IQM, train success, env steps, minutes</summary><div class="scroll"><table>
<tr><th>env</th><th>method</th><th>seeds</th><th>test mean (min&ndash;max)</th><th>IQM [95% CI]</th>
<th>train mean</th><th>paper</th><th>env steps</th><th>minutes per run (max)</th><th>CPU minutes</th></tr>
{% for r in rows %}<tr><td>{{ r.env }}</td><td>{{ r.algo|breakable }}</td><td class="n">{{ r.seeds|join(", ") }}</td>
<td class="n">{{ "%.2f"|format(r.mean) }}{% if r.n > 1 %} ({{ "%.2f"|format(r.min) }}&ndash;{{ "%.2f"|format(r.max) }}){% endif %} &times;{{ r.n }}</td>
<td class="n">{% if r.iqm is not none %}{{ "%.2f"|format(r.iqm) }} [{{ "%.2f"|format(r.iqm_ci95[0]) }}, {{ "%.2f"|format(r.iqm_ci95[1]) }}]{% else %}&ndash;{% endif %}</td>
<td class="n">{{ num(r.train_mean) }}</td><td class="n">{{ num(r.paper) }}{% if r.paper is not none and r.paper_protocol == "train" %} &dagger;{% endif %}</td>
<td class="n">{{ "{:,}".format(r.env_steps) }}</td><td class="n">{{ num(r.wall_time_s / 60, "%.1f") }} ({{ num(r.wall_time_max_s / 60, "%.1f") }})</td>
<td class="n">{{ num(r.cpu_time_s / 60 if r.cpu_time_s is not none else none, "%.1f") }}</td></tr>
{% endfor %}</table></div>
<p class="muted">Minutes: wall time of training and its evaluations; CPU minutes: the trainer's and its evaluation
processes' CPU time.</p></details>

<h2 id="runs">Runs and where they came from</h2>
<table><tr><th>machine</th><th>CPU, CPUs, torch threads</th><th>torch / mujoco / gymnasium / pear</th><th>runs</th></tr>
{% for m in machines %}<tr><td>{{ m.id }}</td><td>{{ m.machine }}</td><td>{{ m.versions }}</td><td class="n">{{ m.runs }}</td></tr>
{% endfor %}</table>
<details><summary>{{ run_rows|length }} runs: folder, scores, revision, machine</summary><div class="scroll"><table>
<tr><th>run</th><th>env</th><th>method</th><th>seed</th><th>test</th><th>train</th><th>env steps</th><th>minutes</th>
<th>revision</th><th>machine</th></tr>
{% for r in run_rows %}<tr><td><code>{{ r.path }}</code></td><td>{{ r.env }}</td><td>{{ r.algo|breakable }}</td><td class="n">{{ r.seed }}</td>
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
    return {"path": os.path.relpath(run.path, out_dir), "env": run.env, "algo": run.algo, "seed": run.seed,
            "test": last.get("test_success"), "train": last.get("train_success"),
            "env_steps": int(last.get("env_steps", 0)), "minutes": (last.get("wall_time") or 0) / 60,
            "cpu_minutes": None if cpu is None else cpu / 60, "revision": revision, "versions": versions,
            "machine": machine, "command": "; ".join(_command(s) for s in run.provenance) or "not recorded"}


#: the most methods the grid gives a column each; with more, a method is a row and an env a column
MAX_GRID_COLUMNS = 8


def _anchor(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "env"


def _breakable(label: str) -> Markup:
    """A long label that wraps at its '+' (``pear-irl+relabel=single``) instead of widening its column."""
    return Markup("<wbr>".join(str(escape(part)) for part in re.split(r"(?=[+])|(?<=,)", str(label))))


def write_page(path: Path, runs: Sequence[Run], rows: list[dict[str, Any]], aggregates: list[dict[str, Any]],
               figures: Sequence[tuple[str, Path, str]], ablations: Sequence[tuple[str, Path, str]],
               pictures: Sequence[tuple[Path, str, dict[str, Any]]], *, title: str,
               run_paths_from: Path, improvement: Sequence[dict[str, Any]] = ()) -> Path:
    """Render the page into ``path``: the env × method grid first, then the aggregates, the figures by env
    (section "" is over all envs), ablations, subgoal pictures and the runs (collapsed); figures are linked
    by their names relative to its folder, run folders relative to ``run_paths_from`` (the folder the page
    ends up in)."""
    import datetime as dt

    out_dir = path.parent
    fig = lambda p, caption: {"src": os.path.relpath(p, out_dir), "name": Path(p).stem, "caption": caption}  # noqa: E731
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
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    env.filters["breakable"] = _breakable
    html = env.from_string(_TEMPLATE).render(
        title=f"PEAR report: {title}", runs=runs, envs=sorted({r.env for r in runs}, key=paper_order),
        built=dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), rows=rows, aggregates=aggregates,
        grid=(g := grid(rows)), transposed=len(g["algos"]) > MAX_GRID_COLUMNS, improvement=list(improvement), sections=sections, overall=by_env.get("", []),
        ablations=[fig(p, c) for _, p, c in ablations],
        pictures=[fig(p, f"{c} Run {meta['run']}, {meta['split']} configuration {meta['index']}.")
                  for p, c, meta in pictures],
        run_rows=run_rows, machines=list(machines.values()), num=_num)
    path.write_text(html)
    return path


_CATALOGUE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>PEAR reports</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1400px; padding: 0 18px 40px; color: #222; }
table { border-collapse: collapse; font-size: 14px; } th, td { padding: 4px 10px; border-bottom: 1px solid #eee; text-align: left; vertical-align: top; }
th { background: #f6f6f6; } .muted { color: #777; } td:first-child { white-space: nowrap; }
</style></head><body>
<h1>PEAR reports</h1>
<p class="muted">Each report is one page over run folders: the env &times; method grid of final held-out success,
curves over training, aggregates and where every run came from. Built {{ built }}.</p>
<table><tr><th>report</th><th>runs</th><th>summary</th></tr>
{% for r in reports %}<tr><td><a href="{{ r.href }}">{{ r.name }}</a></td><td>{{ r.runs }}</td><td>{{ r.line }}</td></tr>
{% endfor %}</table></body></html>
"""


def write_catalogue(folder: Path) -> Path:
    """``folder/index.html``: a link to every report in ``folder`` (a subfolder with index.html and
    summary.json) with a one-line summary: its runs, envs and methods, and the best mean test success per env."""
    import datetime as dt
    import json

    reports = []
    for sub in sorted(p for p in folder.iterdir() if (p / "index.html").is_file() and (p / "summary.json").is_file()):
        rows = json.loads((sub / "summary.json").read_text()).get("rows", [])
        envs = sorted({r["env"] for r in rows}, key=paper_order)
        best = {e: max((r for r in rows if r["env"] == e), key=lambda r: r["mean"]) for e in envs}
        line = (f"{len(envs)} env(s), {len({r['algo'] for r in rows})} method(s); best mean test success: "
                + ", ".join(f"{e} {b['algo']} {b['mean']:.2f}" for e, b in best.items()))
        reports.append({"name": sub.name, "href": f"{sub.name}/index.html", "line": line,
                        "runs": sum(r["n"] + len(r.get("repeats", [])) for r in rows)})
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    path = folder / "index.html"
    path.write_text(env.from_string(_CATALOGUE).render(
        reports=reports, built=dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")))
    return path
