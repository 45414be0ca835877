"""`pear envs`: the registered environments and their shapes."""

from __future__ import annotations

import typer
from rich.table import Table

from pear_cli.common import out_console, print_json


def register(app: typer.Typer) -> None:
    app.command("envs")(envs)


def envs(as_json: bool = typer.Option(False, "--json", help="Print a JSON list instead of a table.")) -> None:
    """List registered environments: ids, observation/goal/action shapes, success threshold, c, horizon, and the
    std of the noise a default `pear collect` puts on every expert action (0: plain demos)."""
    import pear.envs

    rows = [pear.envs.describe(name) for name in pear.envs.REGISTRY]
    if as_json:
        print_json(rows)
        return
    table = Table(title="PEAR environments")
    for col in ("name", "id", "obs", "goal", "action", "δ", "c", "horizon", "substeps", "demo noise"):
        table.add_column(col)
    for r in rows:
        table.add_row(r["name"], r["id"], str(r["observation_shape"]), str(r["goal_shape"]), str(r["action_shape"]),
                      f"{r['delta']:g}", str(r["c"]), str(r["horizon"]), str(r["n_substeps"]), f"{r['demo_noise']:g}")
    out_console.print(table)
