"""`pear bench ...`: speed measurements printed as ratios against baselines measured in the same run."""

from __future__ import annotations

import os
from typing import Optional

import typer
from rich.table import Table

from pear_cli.common import err_console, out_console, print_json

bench_app = typer.Typer(help="Benchmarks; each prints ratios against a baseline measured in the same run (medians).",
                        no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.add_typer(bench_app, name="bench")


@bench_app.command("env")
def bench_env(
    env: str = typer.Option(..., "--env", help="Environment short name or id."),
    steps: int = typer.Option(2000, "--steps", min=1, help="Env steps per repeat."),
    repeats: int = typer.Option(5, "--repeats", min=1, help="Interleaved repeats; medians are reported."),
    reference: Optional[bool] = typer.Option(None, "--reference/--no-reference",
                                             help="Also step the env's Gymnasium-Robotics reference (default: when it has one)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Env steps/s beside the raw mj_step rate of the same model (bound = raw rate / substeps)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import pear.envs
    from pear.envs.bench import benchmark, make_reference

    e = pear.envs.make(env)
    ref_id = getattr(e, "reference_env_id", None)
    ref, skipped = make_reference(ref_id) if ref_id and reference is not False else (None, None)
    result = {"env_id": pear.envs.resolve(env).env_id} | benchmark(e, steps=steps, repeats=repeats, reference=ref)
    if skipped:
        result["reference_skipped"] = skipped
        err_console.print(f"reference skipped: {skipped}", soft_wrap=True)
    if as_json:
        print_json(result)
        return
    table = Table(title=f"bench env {result['env_id']} (medians of {repeats})", show_header=False)
    for key in ("env_steps_per_s", "mj_steps_per_s", "bound_env_steps_per_s", "ratio_to_bound",
                "reference_id", "reference_steps_per_s", "ratio_to_reference"):
        if key in result:
            v = result[key]
            table.add_row(key, f"{v:.3f}" if isinstance(v, float) else str(v))
    out_console.print(table)
