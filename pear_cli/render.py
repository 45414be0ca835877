"""`pear render`: an offscreen picture of a scene (MuJoCo on CPU through OSMesa)."""

from __future__ import annotations

import os
from pathlib import Path

import typer

from pear.errors import PearError
from pear_cli.common import err_console, offscreen_gl


def register(app: typer.Typer) -> None:
    app.command("render")(render)


def render(
    env: str = typer.Option(..., "--env", help="Environment short name or id."),
    out: Path = typer.Option(..., "--out", "-o", help="Output PNG file."),
    split: str = typer.Option("train", "--split", help="Configuration split."),
    index: int = typer.Option(0, "--index", help="Configuration index in the split (0-99)."),
    width: int = typer.Option(640, "--width", help="Image width in pixels."),
    height: int = typer.Option(480, "--height", help="Image height in pixels."),
) -> None:
    """Render one configuration with its goal marker to a PNG.

    Needs an OpenGL backend: on a headless CPU machine `apt-get install libosmesa6` and MUJOCO_GL=osmesa
    (set by default here when no display is present).
    """
    offscreen_gl()
    import matplotlib.image

    import pear.envs

    e = pear.envs.make(env, render_mode="rgb_array", width=width, height=height)
    e.reset(options={"split": split, "index": index})
    try:
        image = e.render()
    except Exception as exc:  # GL backends fail in many ways; one clear line instead of a traceback
        raise PearError(f"rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')}: {exc} "
                        "(install libosmesa6 and set MUJOCO_GL=osmesa)") from None
    finally:
        e.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(out, image)
    err_console.print(f"wrote {out} ({image.shape[1]}x{image.shape[0]})")
