"""The choice between dataset formats: where an export goes, whether its library is installed, which
converter runs. HDF5 is the primary format; LeRobot and Minari are exports (and LeRobot imports)."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from typing import Callable

from pear.data.ids import check_dataset_id
from pear.errors import UsageError

Progress = Callable[[int, int], None]

#: formats `convert` writes from an HDF5 demo file, with the default output beside it
EXPORT_FORMATS = ("lerobot", "minari")


def default_export_out(src: Path, fmt: str) -> Path:
    """Where `convert`/`collect --format` put an export when --out is not given."""
    if fmt == "lerobot":
        return src.with_name(f"{src.stem}_lerobot")
    if fmt == "minari":  # Minari's own datasets root, so that minari.load_dataset finds it as is
        return Path(os.environ.get("MINARI_DATASETS_PATH", Path.home() / ".minari" / "datasets"))
    return Path(str(src).rstrip("/") + ".h5")


def check_export_ready(fmt: str) -> None:
    """Fail before any long work if the library a format needs is missing."""
    if fmt == "lerobot":
        from pear.data.lerobot import lerobot_python
        lerobot_python()
    elif fmt == "minari" and importlib.util.find_spec("minari") is None:
        raise UsageError("Minari export needs Minari: pip install 'pear-hrl[minari]'")


def export(src: Path, fmt: str, out: Path | None = None, *, overwrite: bool = False, dataset_id: str | None = None,
           progress: Progress | None = None) -> dict:
    """Convert between the HDF5 demo format and LeRobot / Minari (``fmt`` lerobot, minari, or hdf5 to read a
    LeRobot dataset back); returns the converter's summary. ``progress(done, total)`` after each episode."""
    out = out or default_export_out(src, fmt)
    if dataset_id is not None:
        check_dataset_id(dataset_id, "minari" if fmt == "minari" else "lerobot")
    if fmt == "lerobot":
        from pear.data.lerobot import export_lerobot
        return export_lerobot(src, out, repo_id=dataset_id, overwrite=overwrite, progress=progress)
    if fmt == "minari":
        from pear.data.minari import export_minari
        check_export_ready(fmt)
        return export_minari(src, out, dataset_id=dataset_id, overwrite=overwrite, progress=progress)
    from pear.data.lerobot import import_lerobot
    return import_lerobot(src, out, repo_id=dataset_id, overwrite=overwrite, progress=progress)
