"""`pear render`: an offscreen picture of a scene (MuJoCo on CPU through OSMesa)."""

from __future__ import annotations

import os
from pathlib import Path

import typer

from pear.errors import PearError, UsageError
from pear.splits import SPLIT_SIZE, SPLITS
from pear_cli.common import err_console, offscreen_gl


def register(app: typer.Typer) -> None:
    app.command("render")(render)


def render(
    env: str = typer.Option(..., "--env", help="Environment short name or id."),
    out: Path = typer.Option(..., "--out", "-o", help="Output PNG file."),
    split: str = typer.Option("train", "--split", help="Configuration split: train, valid or test."),
    index: int = typer.Option(0, "--index", min=0, max=SPLIT_SIZE - 1,
                              help=f"Configuration index in the split (0-{SPLIT_SIZE - 1})."),
    width: int = typer.Option(640, "--width", min=1, max=16384,
                              help="Image width in pixels (at most the env's offscreen framebuffer)."),
    height: int = typer.Option(480, "--height", min=1, max=16384,
                               help="Image height in pixels (at most the env's offscreen framebuffer)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output file."),
) -> None:
    """Render one configuration with its goal marker to a PNG.

    Needs an OpenGL backend: on a headless CPU machine `apt-get install libosmesa6` and MUJOCO_GL=osmesa
    (set by default here when no display is present).
    """
    from pear.outputs import atomic_output, check_output

    if split not in SPLITS:
        raise UsageError(f"--split must be one of {', '.join(SPLITS)}, got {split!r}")
    check_output(out, overwrite=overwrite)
    offscreen_gl()
    import matplotlib.image

    import pear.envs

    e = pear.envs.make(env, render_mode="rgb_array", width=width, height=height)
    try:
        e.reset(options={"split": split, "index": index})
        image = e.render()
    except Exception as exc:  # GL backends fail in many ways; one clear line instead of a traceback
        raise PearError(f"rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')}: {exc} "
                        "(install libosmesa6 and set MUJOCO_GL=osmesa)") from None
    finally:
        e.close()
    with atomic_output(out, overwrite=overwrite) as tmp:
        matplotlib.image.imsave(tmp, image, format="png")
    err_console.print(f"wrote {out} ({image.shape[1]}x{image.shape[0]})")
