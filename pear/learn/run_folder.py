"""The files of a run folder and their writers and readers, shared by the trainer that writes them and the
report that reads them (the report must not import the trainer, which pulls in the MuJoCo environments;
torch is imported only by the functions that need it).

Every file is written to a temporary name and renamed into place, so a kill never leaves half a file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Sequence

from pear.errors import DataError

CONFIG, METRICS, CHECKPOINT, SNAPSHOTS = "config.json", "metrics.jsonl", "checkpoint.pt", "snapshots"
#: the env options the run trained and evaluated with (from the demo file), for reports to tell variants apart
ENV_FILE = "env.json"
#: where the run came from: revision, library versions, machine (one entry per start; pear.learn.provenance)
PROVENANCE = "provenance.json"


def atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def atomic_save(obj: Any, path: Path) -> None:
    """``torch.save`` to a temporary name, then rename into place."""
    import torch

    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def write_metrics(path: Path, rows: Sequence[dict]) -> None:
    atomic_write_text(path, "".join(json.dumps(r) + "\n" for r in rows))


def add_provenance(run: Path, entry: dict[str, Any], update: bool = False) -> None:
    """Append a start's entry to the run's ``provenance.json`` (or, ``update``, add fields to the last one)."""
    path = run / PROVENANCE
    starts: list[dict[str, Any]] = []
    if path.exists():
        try:
            starts = json.loads(path.read_text())["starts"]
        except (ValueError, KeyError, TypeError) as exc:
            raise DataError(f"cannot read {path}: {exc}") from exc
    if update and starts:
        starts[-1].update(entry)
    else:
        starts.append(entry)
    atomic_write_text(path, json.dumps({"starts": starts}, indent=1) + "\n")


def snapshot_path(run: Path, env_steps: int) -> Path:
    return run / SNAPSHOTS / f"step_{env_steps:08d}.pt"


def list_snapshots(run: str | os.PathLike) -> list[tuple[int, Path]]:
    """(env steps, path) of a run folder's policy snapshots, by env steps; [] for a run without any."""
    found = []
    for path in (Path(run) / SNAPSHOTS).glob("step_*.pt"):
        digits = path.stem[len("step_"):]
        if digits.isdigit():
            found.append((int(digits), path))
    return sorted(found)


def load_snapshot(path: str | os.PathLike, map_location: Any = "cpu") -> dict[str, Any]:
    """A snapshot written by the trainer: ``env_steps``, ``step`` (grid point) and ``policy`` (for the
    agent's ``load_policy_state``)."""
    import torch

    try:
        return torch.load(path, weights_only=True, map_location=map_location)
    except Exception as exc:
        raise DataError(f"cannot read policy snapshot {path}: {exc}") from exc
