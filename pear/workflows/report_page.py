"""``index.html`` of a report: one self-contained page (images beside it, no network) with the tables,
every figure with its caption, the subgoal pictures and, for every run, where it came from."""

from __future__ import annotations

import os
import shlex
from pathlib import Path
from typing import Any, Sequence

import jinja2

from pear.workflows.report_runs import Run, cpu_seconds

_TEMPLATE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1180px; padding: 0 18px 40px; color: #222; }
h1 { font-size: 1.5em; margin: 18px 0 4px; } h2 { font-size: 1.2em; margin-top: 28px; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 13px; margin: 8px 0; } th, td { padding: 3px 8px; border-bottom: 1px solid #eee; }
th { text-align: left; background: #f6f6f6; position: sticky; top: 0; } td.n { text-align: right; font-variant-numeric: tabular-nums; }
figure { display: inline-block; vertical-align: top; margin: 8px 12px 16px 0; max-width: 560px; }
figure.wide { max-width: 100%; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 12.5px; color: #444; } .muted { color: #777; } code { font-size: 12px; }
details { margin: 6px 0; } .scroll { overflow-x: auto; }
</style></head><body>
<h1>{{ title }}</h1>
<p class="muted">{{ runs|length }} runs, {{ envs|length }} env(s): {{ envs|join(", ") }}. Built {{ built }}.
Success is the share of configurations whose final achieved goal is within the env's &delta; of the goal,
with the deterministic actor; test configurations are held out from the demos and training.</p>

<h2>Final success per environment</h2>
<div class="scroll"><table>
<tr><th>env</th><th>algorithm</th><th>seeds</th><th>test mean (min&ndash;max)</th><th>IQM [95% CI]</th>
<th>train mean</th><th>paper</th><th>env steps</th><th>minutes per run (max)</th><th>CPU minutes</th></tr>
{% for r in rows %}<tr><td>{{ r.env }}</td><td>{{ r.algo }}</td><td class="n">{{ r.seeds|join(", ") }}</td>
<td class="n">{{ "%.2f"|format(r.mean) }} ({{ "%.2f"|format(r.min) }}&ndash;{{ "%.2f"|format(r.max) }})</td>
<td class="n">{{ "%.2f"|format(r.iqm) }} [{{ "%.2f"|format(r.iqm_ci95[0]) }}, {{ "%.2f"|format(r.iqm_ci95[1]) }}]</td>
<td class="n">{{ num(r.train_mean) }}</td><td class="n">{{ num(r.paper) }}{% if r.paper is not none and r.paper_protocol == "train" %} &dagger;{% endif %}</td>
<td class="n">{{ "{:,}".format(r.env_steps) }}</td><td class="n">{{ num(r.wall_time_s / 60, "%.1f") }} ({{ num(r.wall_time_max_s / 60, "%.1f") }})</td>
<td class="n">{{ num(r.cpu_time_s / 60 if r.cpu_time_s is not none else none, "%.1f") }}</td></tr>
{% endfor %}</table></div>
<p class="muted">IQM: interquartile mean over seeds with rliable's stratified-bootstrap 95% confidence interval.
Paper: the end-of-training success of the paper's own curves, read by eye (&plusmn;0.03); &dagger;: the paper's
number is train success (no held-out rollouts there), compare it with the train column. Minutes: wall time of
training and its evaluations; CPU minutes: the trainer's and its evaluation processes' CPU time.</p>
{% if aggregates %}<h3>Over all environments</h3><table>
<tr><th>algorithm</th><th>envs</th><th>seeds</th><th>mean</th><th>IQM [95% CI]</th></tr>
{% for a in aggregates %}<tr><td>{{ a.algo }}</td><td>{{ a.envs|join(", ") }}</td><td class="n">{{ a.seeds|join(", ") }}</td>
<td class="n">{{ "%.2f"|format(a.mean) }}</td>
<td class="n">{{ "%.2f"|format(a.iqm) }} [{{ "%.2f"|format(a.iqm_ci95[0]) }}, {{ "%.2f"|format(a.iqm_ci95[1]) }}]</td></tr>
{% endfor %}</table>{% endif %}

<h2>Figures</h2>
{% for f in figures %}<figure><img src="{{ f.src }}" alt="{{ f.src }}"><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}
{% if ablations %}<h2>Ablations</h2>
{% for f in ablations %}<figure><img src="{{ f.src }}" alt="{{ f.src }}"><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}{% endif %}
{% if pictures %}<h2>Subgoal pictures</h2>
{% for f in pictures %}<figure class="wide"><img src="{{ f.src }}" alt="{{ f.src }}"><figcaption><b>{{ f.name }}</b>. {{ f.caption }}</figcaption></figure>
{% endfor %}{% endif %}

<h2>Runs</h2>
<div class="scroll"><table>
<tr><th>run</th><th>env</th><th>algorithm</th><th>seed</th><th>test</th><th>train</th><th>env steps</th><th>minutes</th>
<th>revision</th><th>torch / mujoco / gymnasium / pear</th><th>machine</th></tr>
{% for r in run_rows %}<tr><td><code>{{ r.path }}</code></td><td>{{ r.env }}</td><td>{{ r.algo }}</td><td class="n">{{ r.seed }}</td>
<td class="n">{{ num(r.test) }}</td><td class="n">{{ num(r.train) }}</td><td class="n">{{ "{:,}".format(r.env_steps) }}</td>
<td class="n">{{ num(r.minutes, "%.1f") }}</td><td><code>{{ r.revision }}</code></td><td>{{ r.versions }}</td><td>{{ r.machine }}</td></tr>
{% endfor %}</table></div>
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


def write_page(path: Path, runs: Sequence[Run], rows: list[dict[str, Any]], aggregates: list[dict[str, Any]],
               figures: Sequence[tuple[Path, str]], ablations: Sequence[tuple[Path, str]],
               pictures: Sequence[tuple[Path, str, dict[str, Any]]], *, title: str,
               run_paths_from: Path) -> Path:
    """Render the page into ``path``; figures are linked by their names relative to its folder, run
    folders relative to ``run_paths_from`` (the folder the page ends up in)."""
    import datetime as dt

    out_dir = path.parent
    fig = lambda p, caption: {"src": os.path.relpath(p, out_dir), "name": Path(p).stem, "caption": caption}
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    html = env.from_string(_TEMPLATE).render(
        title=f"PEAR report: {title}", runs=runs, envs=sorted({r.env for r in runs}),
        built=dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), rows=rows, aggregates=aggregates,
        figures=[fig(p, c) for p, c in figures], ablations=[fig(p, c) for p, c in ablations],
        pictures=[fig(p, f"{c} Run {meta['run']}, {meta['split']} configuration {meta['index']}.")
                  for p, c, meta in pictures],
        run_rows=[run_row(r, run_paths_from) for r in sorted(runs, key=lambda r: (r.env, r.algo, r.seed))], num=_num)
    path.write_text(html)
    return path
