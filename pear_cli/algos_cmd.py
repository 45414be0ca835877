"""`pear algos`: the algorithms, what each is, and the environments it runs on."""

from __future__ import annotations

import dataclasses

import typer
from rich.table import Table

from pear_cli.common import out_console, print_json


def register(app: typer.Typer) -> None:
    app.command("algos")(algos)


def algos(as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table.")) -> None:
    """Every algorithm `pear train --algo` takes: one line of what it is and the registered envs it runs on."""
    import pear.envs
    from pear.learn.algos import algo_table

    rows = algo_table(list(pear.envs.REGISTRY))
    if as_json:
        print_json([dataclasses.asdict(r) for r in rows])
        return
    table = Table(title="algorithms (pear train --algo)")
    for col in ("algo", "what it is", "envs"):
        table.add_column(col, overflow="fold")
    for r in rows:
        table.add_row(r.name, r.summary, ", ".join(r.envs))
    out_console.print(table)
