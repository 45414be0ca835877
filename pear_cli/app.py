"""The `pear` command: a thin typer front end over the library (see `pear --help`)."""

from __future__ import annotations

import gc
import importlib
import signal
import sys
from typing import Optional

import typer
from typer.exceptions import Abort, Exit, TyperException

import pear
from pear.errors import Interrupted, PearError, one_line, os_errno, os_error

app = typer.Typer(
    name="pear",
    help="PEAR tool suite: environments, scripted experts, demo datasets, hierarchical RL training and evaluation.\n\n"
    "Exit codes: 0 ok, 1 failed result, 2 usage error (unknown env/algo, bad option, missing file), "
    "3 bad data (corrupt/inconsistent file, NaN), 4 the system refused (permission, read-only or full disk, a "
    "folder where a file is meant, another pear process writing that output), 130 interrupted.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
)

#: modules that add commands; each exposes ``register(app)``
COMMAND_MODULES = [
    "pear_cli.envs_cmd",
    "pear_cli.algos_cmd",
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


#: set by the SIGTERM handler: a signal that lands inside an import can surface as an ImportError or as a
#: silent exit code instead of a KeyboardInterrupt, and still has to end as "interrupted"
_terminated = False


def _sigterm(signum: int, frame: object) -> None:
    global _terminated
    _terminated = True
    raise KeyboardInterrupt


def _fail(message: str, code: int) -> int:
    sys.stderr.write(f"error: {one_line(message)}\n")
    return code


def run(argv: list[str]) -> int:
    """Run the CLI on ``argv`` and return the exit code; errors become one line on stderr."""
    try:
        result = app(args=argv, prog_name="pear", standalone_mode=False)
        code = result if isinstance(result, int) else 0
    except Exit as exc:
        code = exc.exit_code
    except TyperException as exc:  # bad options, missing arguments: usage errors
        return _fail(f"{exc.format_message()} (see `pear {' '.join(argv[:1])} --help`)", 2)
    except (Abort, KeyboardInterrupt):
        return _fail("interrupted", Interrupted.exit_code)
    except PearError as exc:
        return _fail(str(exc), exc.exit_code)
    except OSError as exc:  # the file system refused (h5py, PIL and matplotlib raise OSError subclasses too)
        err = os_error(exc)
        return _fail(str(err), err.exit_code)
    except RuntimeError as exc:  # h5py reports some failed writes (a full disk) as RuntimeError with an errno
        if _terminated or not os_errno(exc):
            if _terminated:
                return _fail("interrupted", Interrupted.exit_code)
            raise
        err = os_error(exc)
        return _fail(str(err), err.exit_code)
    except Exception:
        if not _terminated:
            raise
        return _fail("interrupted", Interrupted.exit_code)
    return _fail("interrupted", Interrupted.exit_code) if _terminated else code


def _unraisable(info: "sys.UnraisableHookArgs") -> None:
    """After a failed write (a full disk), h5py's destructors fail again on the same file, each failure an
    "Exception ignored" report; the command has reported the failure in its one line already. These echoes
    (an OSError or RuntimeError that carries an errno) are dropped; anything else is reported as usual."""
    exc = info.exc_value
    if not (isinstance(exc, (OSError, RuntimeError)) and os_errno(exc) is not None):
        sys.__unraisablehook__(info)


def main() -> None:
    signal.signal(signal.SIGTERM, _sigterm)
    sys.unraisablehook = _unraisable
    code = run(sys.argv[1:])
    gc.collect()  # the objects of a failed write go while the hook is in place (at exit it is not)
    sys.exit(code)


if __name__ == "__main__":
    main()
