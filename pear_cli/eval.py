"""`pear eval`: success rate and non-stationarity of a trained run on held-out configurations."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from pear.errors import UsageError
from pear.splits import SPLIT_SIZE
from pear_cli.common import DEVICE_HELP, out_console, print_json


def register(app: typer.Typer) -> None:
    app.command("eval")(eval_run)


def eval_run(
    run: Path = typer.Option(..., "--run", help="Run folder written by `pear train`."),
    split: str = typer.Option("test", "--split", help="Configuration split: test, valid or train."),
    episodes: int = typer.Option(SPLIT_SIZE, "--episodes", "-n", min=1, max=SPLIT_SIZE,
                                 help="Episodes (configurations 0..n-1 of the split)."),
    device: str = typer.Option("auto", "--device", help=DEVICE_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Deterministic actor on configurations of a split: success rate, and the mean distance between each
    proposed subgoal and the achieved goal c steps later (non-stationarity, hierarchical agents only)."""
    from pear.learn.device import resolve_device
    from pear.learn.evaluation import evaluate
    from pear.learn.trainer import load_run

    from pear.splits import SPLITS

    if split not in SPLITS:
        raise UsageError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    trainer, cfg = load_run(run, device=resolve_device(device))
    result = {"run": str(run), "algo": cfg.algo, "env": cfg.env, "env_steps": trainer.env_steps, "split": split}
    result |= evaluate(trainer.eval_env, trainer.agent, split, episodes)
    if as_json:
        print_json(result)
        return
    table = Table(title=f"eval {run} on {split}", show_header=False)
    for k, v in result.items():
        table.add_row(k, f"{v:.3f}" if isinstance(v, float) else str(v))
    out_console.print(table)
