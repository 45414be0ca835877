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

from pear.errors import DataError, UsageError
from pear.outputs import remove, temp_path, write_failure, write_text

CONFIG, METRICS, CHECKPOINT, SNAPSHOTS = "config.json", "metrics.jsonl", "checkpoint.pt", "snapshots"
#: the env options the run trained and evaluated with (from the demo file), for reports to tell variants apart
ENV_FILE = "env.json"
#: what its demo file held (``pear dataset info --json``: counts and the collection settings, e.g. a share of
#: noisy episodes), for reports to tell a run on other demos from the preset's seeds
DEMOS_FILE = "demos.json"
#: the achieved goals of the run's first demo, whose cuts each re-population's statistics list (demo0_subgoals)
DEMO0_FILE = "demo0.json"
#: where the run came from: revision, library versions, machine (one entry per start; pear.learn.provenance)
PROVENANCE = "provenance.json"


def atomic_write_text(path: Path, text: str) -> None:
    """Replace ``path`` with ``text`` through a temporary beside it (removed if the write fails)."""
    write_text(path, text)


def atomic_save(obj: Any, path: Path) -> None:
    """``torch.save`` to a temporary name, then rename into place. A failed save (a full disk: torch reports
    it as RuntimeError) removes the temporary and is one PearError naming the file."""
    import torch

    tmp = temp_path(path)
    try:
        torch.save(obj, tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        remove(tmp)
        if isinstance(exc, (OSError, RuntimeError)):
            raise write_failure(exc, path) from None
        raise


def read_json(path: Path) -> Any:
    """A JSON file of a run folder; DataError for one that is cut, binary or not JSON."""
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError is a ValueError
        raise DataError(f"{path}: unreadable ({' '.join(str(exc).split())})") from None


def read_config(run: str | os.PathLike):
    """The :class:`~pear.learn.config.TrainConfig` of a run folder's config.json. A file that is not JSON,
    or whose values fail the fields' types, choices or ranges, is bad data (DataError)."""
    from pear.learn.config import TrainConfig

    path = Path(run) / CONFIG
    raw = read_json(path)
    if not isinstance(raw, dict):
        raise DataError(f"{path}: not a config (a JSON object of fields)")
    if isinstance(raw.get("env"), str):
        raw["env"] = recorded_env(run, raw["env"])
    try:
        return TrainConfig.from_dict(raw)
    except UsageError as exc:
        raise DataError(f"{path}: {exc}") from None


def recorded_env(run: str | os.PathLike, env: str) -> str:
    """The env a run folder trained on, by the short name it has now: the one of the env id its env.json
    records (a short name moves to each new version: ``rope`` of a ``pear/Rope-v1`` run is ``rope-v1``);
    a run without an env id was made before its env had versions, and a short name that has moved since
    (``pear.envs.UNVERSIONED``) means the oldest version there. An id no longer registered keeps ``env``."""
    from pear.envs import REGISTRY, UNVERSIONED

    path = Path(run) / ENV_FILE
    recorded = read_json(path) if path.is_file() else {}
    env_id = recorded.get("env_id") if isinstance(recorded, dict) else None
    if not env_id:
        return UNVERSIONED.get(env, env)
    return next((e.name for e in REGISTRY.values() if e.env_id == env_id), env)


def write_metrics(path: Path, rows: Sequence[dict]) -> None:
    atomic_write_text(path, "".join(json.dumps(r) + "\n" for r in rows))


def add_provenance(run: Path, entry: dict[str, Any], update: bool = False) -> None:
    """Append a start's entry to the run's ``provenance.json`` (or, ``update``, add fields to the last one)."""
    path = run / PROVENANCE
    starts: list[dict[str, Any]] = []
    if path.exists():
        try:
            starts = list(read_json(path)["starts"])
        except (KeyError, TypeError) as exc:
            raise DataError(f"cannot read {path}: {exc}") from None
    if update and starts and isinstance(starts[-1], dict):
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
