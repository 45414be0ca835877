"""The `pear` command: a thin typer front end over the library (see `pear --help`)."""

from __future__ import annotations

import importlib
import signal
import sys
from typing import Optional

import typer
from typer.exceptions import Abort, Exit, TyperException

import pear
from pear.errors import Interrupted, PearError

app = typer.Typer(
    name="pear",
    help="PEAR tool suite: environments, scripted experts, demo datasets, hierarchical RL training and evaluation.\n\n"
    "Exit codes: 0 ok, 1 failed result, 2 usage error (unknown env/algo, bad option, missing file), "
    "3 bad data (corrupt/inconsistent file, NaN), 130 interrupted.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
)

#: modules that add commands; each exposes ``register(app)``
COMMAND_MODULES = [
    "pear_cli.envs_cmd",
    "pear_cli.collect_cmd",
    "pear_cli.dataset",
    "pear_cli.bench",
    "pear_cli.render",
    "pear_cli.report",
    "pear_cli.train", "pear_cli.eval", "pear_cli.relabel", "pear_cli.bench_learn",
    "pear_cli.sweep",
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"pear {pear.__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Optional[bool] = typer.Option(None, "--version", callback=_version, is_eager=True,
                                           help="Print the version and exit."),
) -> None:
    """PEAR tool suite."""


for _name in COMMAND_MODULES:
    importlib.import_module(_name).register(app)


def _sigterm(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def run(argv: list[str]) -> int:
    """Run the CLI on ``argv`` and return the exit code; errors become one line on stderr."""
    try:
        result = app(args=argv, prog_name="pear", standalone_mode=False)
        return result if isinstance(result, int) else 0
    except Exit as exc:
        return exc.exit_code
    except TyperException as exc:  # bad options, missing arguments: usage errors
        sys.stderr.write(f"error: {exc.format_message()} (see `pear {' '.join(argv[:1])} --help`)\n")
        return 2
    except (Abort, KeyboardInterrupt):
        sys.stderr.write("error: interrupted\n")
        return Interrupted.exit_code
    except PearError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return exc.exit_code


def main() -> None:
    signal.signal(signal.SIGTERM, _sigterm)
    sys.exit(run(sys.argv[1:]))


if __name__ == "__main__":
    main()
