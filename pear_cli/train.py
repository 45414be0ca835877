"""`pear train`: train one algorithm on one environment into a run folder (resumable)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Optional

import typer
from rich.table import Table

from pear.errors import UsageError
from pear.learn.algos import ALGOS
from pear.splits import MAX_SEED
from pear.overrides import parse_sets
from pear_cli.common import DEVICE_HELP, err_console, out_console, print_json, progress_bar

if TYPE_CHECKING:
    from pear.learn.config import TrainConfig


ALGO_NAMES = ", ".join(ALGOS)


def register(app: typer.Typer) -> None:
    app.command("train")(train)


def train(
    algo: str = typer.Option(..., "--algo", help=f"Algorithm: {ALGO_NAMES} (`pear algos` says what each is)."),
    env: str = typer.Option(..., "--env", help="Environment short name (see `pear envs`)."),
    seed: int = typer.Option(0, "--seed", min=0, max=MAX_SEED, help="Seed of networks, exploration and sampling."),
    preset: str = typer.Option("cpu", "--preset", help="cpu (learns in minutes on 2 cores) or paper (authors' sizes)."),
    steps: Optional[int] = typer.Option(None, "--steps", min=1,
                                        help="Total env steps \\[default: the preset's per-env value]."),
    demos: Optional[Path] = typer.Option(None, "--demos", help="Demo HDF5 file \\[default: data/<env>_demos.h5]."),
    sets: Optional[list[str]] = typer.Option(None, "--set", help="Override any config field, key=value, by its flat "
                                             "or dotted name: psi=0.05, imitation.psi=0.05 (repeatable)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Run folder \\[default: runs/<algo>-<env>-s<seed>]."),
    resume: bool = typer.Option(False, "--resume", help="Continue the run folder's checkpoint."),
    device: str = typer.Option("auto", "--device", help=DEVICE_HELP),
    tensorboard: Optional[Path] = typer.Option(None, "--tensorboard", help="Also write every metrics row's numbers "
                                               "to TensorBoard event files in this folder (pip install "
                                               "'pear-hrl\\[tensorboard]')."),
    as_json: bool = typer.Option(False, "--json", help="Print the metrics rows as JSON (no progress bar)."),
    show_config: bool = typer.Option(False, "--show-config", help="Print the resolved configuration (every field, "
                                     "its value and what it does) and exit without training; with --json as JSON."),
) -> None:
    """Train with the one shared loop; writes config.json, metrics.jsonl and checkpoint.pt to the run folder.

    Every option and --set value is checked against its range before anything runs. The run folder is
    locked while training writes it: a second `pear train` into the same folder gets one line (exit 4).
    """
    from pear.learn.device import resolve_device
    from pear.learn.presets import resolve
    from pear.learn.run_folder import CHECKPOINT
    from pear.learn.trainer import Trainer
    from pear.outputs import check_output

    dev = resolve_device(device)
    overrides = parse_sets(sets)
    overrides["seed"] = seed
    if steps is not None:
        overrides["steps"] = steps
    if demos is None and "demos" not in overrides and Path("data", f"{env}_demos.h5").exists():
        demos = Path("data", f"{env}_demos.h5")
    if demos is not None:
        overrides["demos"] = str(demos)
    cfg = resolve(algo, env, preset, overrides, device=dev)
    if show_config:
        _print_config(cfg, as_json)
        return
    out = out or Path("runs") / f"{algo}-{env}-s{seed}"
    check_output(out, overwrite=True, inputs=[cfg.demos] if cfg.demos else [], kind="dir")
    if (out / CHECKPOINT).exists() and not resume:
        raise UsageError(f"{out} already holds a run; pass --resume to continue it or choose another --out")
    trainer = Trainer(cfg, out, device=dev, tensorboard=tensorboard)
    resumed = trainer.resume() if resume else False
    with progress_bar(disable=as_json) as bar:
        task = bar.add_task(f"train {algo} on {env}", total=cfg.steps, completed=trainer.env_steps, unit="env steps",
                            note="resumed" if resumed else "")

        def progress(step: int, row: dict | None) -> None:
            note = f"test success {row['test_success']:.2f}" if row else None
            bar.update(task, completed=step, **({"note": note} if note else {}))
            if row and not as_json:
                err_console.print(f"step {row['step']:>8}: test {row['test_success']:.2f} "
                                  f"train {row['train_success']:.2f} ({row['wall_time']:.0f} s)")

        rows = trainer.run(progress)
    if as_json:
        print_json({"run": str(out), "metrics": rows})
        return
    last = rows[-1]
    table = Table(title=f"{algo} on {env}, seed {seed} -> {out}", show_header=False)
    for key in ("env_steps", "test_success", "test_episodes", "train_success", "nonstationarity", "wall_time",
                "relabel_time"):
        v = last.get(key)
        table.add_row(key, f"{v:.3f}" if isinstance(v, float) else str(v))
    out_console.print(table)


def _print_config(cfg: "TrainConfig", as_json: bool) -> None:
    """Every field as resolved (defaults <- algorithm <- preset on this env <- --set), group by group, with
    its help; a field's flat --set name in parentheses where it differs from the dotted one."""
    import dataclasses

    from rich.markup import escape

    if as_json:
        print_json(dataclasses.asdict(cfg))
        return
    table = Table(title=f"{cfg.algo} on {cfg.env}, preset {cfg.preset}")
    for col in ("field", "value", "help"):
        table.add_column(col, overflow="fold")
    group = ""
    for flat, dotted, value, help_text in cfg.fields():
        here = dotted.partition(".")[0] if "." in dotted else ""
        if here != group:
            table.add_section()
            group = here
        name = dotted if dotted.rpartition(".")[2] == flat else f"{dotted} ({flat})"
        table.add_row(escape(name), escape(str(value)), escape(help_text))
    out_console.print(table)
