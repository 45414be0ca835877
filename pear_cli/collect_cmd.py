"""`pear collect`: scripted-expert demonstrations into a crash-safe HDF5 file."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from pear.errors import PearError, UsageError
from pear.splits import MAX_SEED, SPLIT_SIZE

from pear.overrides import parse_sets
from pear_cli.common import err_console, export_with_progress, print_json, progress_bar


def register(app: typer.Typer) -> None:
    app.command("collect")(collect)


def collect(
    env: str = typer.Option(..., "--env", help="Environment short name or id (see `pear envs`)."),
    episodes: int = typer.Option(100, "--episodes", "-n", min=1, max=SPLIT_SIZE,
                                 help=f"Number of demos to keep: one per configuration of the split, so at most "
                                 f"{SPLIT_SIZE}."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Output HDF5 file \\[default: data/<env>_demos.h5]."),
    seed: int = typer.Option(0, "--seed", min=0, max=MAX_SEED,
                             help="Seed of the attempt plan (configuration order, reset seeds)."),
    split: str = typer.Option("train", "--split", help="Configuration split the expert runs on: train, valid or test."),
    keep_failed: bool = typer.Option(False, "--keep-failed", help="Also keep episodes where the expert failed."),
    resume: bool = typer.Option(False, "--resume", help="Continue an interrupted file (same env, kwargs, seed, split)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output file (the new one is built "
                                   "under a temporary name and replaces the old one only when complete)."),
    max_attempts: Optional[int] = typer.Option(None, "--max-attempts", min=1,
                                               help="Stop after this many expert attempts \\[default: 3 x episodes]."),
    env_set: Optional[list[str]] = typer.Option(None, "--set", help="Environment option key=value, e.g. goal_mode=fixed "
                                                "(repeatable; an option the env does not take is a usage error)."),
    noisy_share: Optional[float] = typer.Option(None, "--noisy-share", min=0.0, max=1.0,
                                                help="Share of the attempts whose expert actions get Gaussian noise "
                                                "(varied or sub-optimal demos; those that still succeed are kept) "
                                                "\\[default: 1 on an env whose `pear envs` lists a demo noise "
                                                "(one whose single start would repeat one demo); else 0]."),
    noise_std: Optional[float] = typer.Option(None, "--noise-std", min=0.0,
                                              help="Std of that noise, in action units (actions lie in \\[-1, 1]); "
                                              "needed with --noisy-share \\[default: the env's demo noise in `pear envs`]."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON (no progress bar)."),
    formats: str = typer.Option("hdf5", "--format", help="Comma-separated: hdf5 (always written: the crash-safe "
                                "primary), lerobot (FILE_lerobot/), minari; exports are made once collection is done "
                                "(an existing export needs --overwrite or --resume)."),
) -> None:
    """Run the environment's scripted expert and write demonstrations (robomimic-layout HDF5)."""
    import pear.workflows.collect
    import pear.envs
    from pear.data.formats import EXPORT_FORMATS, check_export_ready

    exports = [f.strip() for f in formats.split(",") if f.strip() and f.strip() != "hdf5"]
    for fmt in exports:
        if fmt not in EXPORT_FORMATS:
            raise UsageError(f"--format takes hdf5, {', '.join(EXPORT_FORMATS)}; got {fmt!r}")
        check_export_ready(fmt)

    entry = pear.envs.resolve(env)
    out = out or Path("data") / f"{entry.name}_demos.h5"
    _check_exports(out, entry.name, exports, overwrite or resume)
    with progress_bar(disable=as_json) as bar:
        task = bar.add_task(f"collect {entry.name}", total=episodes, note="")

        def on_progress(kept: int, attempts: int) -> None:
            bar.update(task, completed=kept, note=f"{attempts} attempts")

        result = pear.workflows.collect.collect(entry.name, episodes, out, seed=seed, split=split, keep_failed=keep_failed,
                                      resume=resume, overwrite=overwrite, env_kwargs=parse_sets(env_set),
                                      max_attempts=max_attempts, noisy_share=noisy_share, noise_std=noise_std,
                                      progress=on_progress)
    summary = result.to_dict()
    if as_json:
        print_json(summary)
    else:
        table = Table(title=f"collected {result.env_id} -> {out}", show_header=False)
        for key in ("kept", "attempts", "expert_success_rate", "unstable", "steps", "wall_s", "steps_per_s"):
            v = summary[key]
            table.add_row(key, f"{v:.3f}" if isinstance(v, float) else str(v))
        err_console.print(table)
    if result.kept >= episodes:
        for fmt in exports:
            done = export_with_progress(out, fmt, overwrite=overwrite or resume, show=not as_json)
            if not as_json:
                err_console.print(f"{fmt}: {done['out']}")
    if result.kept < episodes:
        raise PearError(f"only {result.kept} of {episodes} demos after {result.attempts} attempts (file is valid)")


def _check_exports(out: Path, env_name: str, exports: list[str], overwrite: bool) -> None:
    """Refuse before collecting an export target that exists (without --overwrite or --resume)."""
    from pear.data.formats import default_export_out
    from pear.data.minari import default_dataset_id
    from pear.outputs import check_output

    for fmt in exports:
        target = default_export_out(out, fmt)
        if fmt == "minari":
            target = target / default_dataset_id(env_name)
        check_output(target, overwrite=overwrite, inputs=[out], kind="dir", option=f"--format {fmt}")
