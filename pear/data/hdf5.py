"""Demonstrations in HDF5, robomimic layout plus PEAR's extras; the one reader of the project.

Layout (``pear_format_version`` 1)::

    /                     attrs: pear_format_version
    /data                 attrs: total (steps), num_demos, attempts, env_args (JSON), complete
    /data/demo_<i>/       attrs: num_samples, split, config_index, seed, success, committed
        actions (N, A) float32   rewards (N,)   dones (N,) uint8   successes (N,) uint8
        states (N, D)            mj_getState(mjSTATE_INTEGRATION) before each action
        obs/<key> (N, d)         next_obs/<key> (N, d)      keys: observation, achieved_goal, desired_goal
    /mask/<split>         names of the committed demos of each split (train / valid / test)

Crash safety: a demo group gets ``committed = 1`` only after all its datasets are written; then the
counters and masks are updated and the file is flushed. A ``kill -9`` therefore leaves at most one
uncommitted group, which every reader ignores and ``DemoWriter(resume=True)`` deletes.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import h5py
import numpy as np

from pear.errors import DataError, UsageError
from pear.splits import SPLITS

FORMAT_VERSION = 1
OBS_KEYS = ("observation", "achieved_goal", "desired_goal")


@dataclass
class Episode:
    """One demonstration: N transitions with the states and goals needed for replay and relabeling."""

    obs: dict[str, np.ndarray]
    next_obs: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    successes: np.ndarray
    states: np.ndarray
    success: bool
    split: str
    config_index: int
    seed: int
    env_id: str = ""
    unstable: bool = False

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    def state_sequence(self, key: str = "observation") -> np.ndarray:
        """s_0 .. s_N for one observation key: obs rows plus the final next_obs row."""
        return np.concatenate([self.obs[key], self.next_obs[key][-1:]], axis=0)


@dataclass
class DatasetInfo:
    """What ``pear dataset info`` prints."""

    path: str
    env_id: str
    env_args: dict[str, Any]
    episodes: int
    steps: int
    successful: int
    attempts: int
    complete: bool
    splits: dict[str, int]
    uncommitted: int
    mean_length: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def demo_success_rate(self) -> float:
        return self.successful / self.episodes if self.episodes else 0.0

    @property
    def expert_success_rate(self) -> float:
        """Successful attempts over all expert attempts (failed ones may have been dropped)."""
        return self.successful / self.attempts if self.attempts else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path, "env_id": self.env_id, "env_args": self.env_args, "episodes": self.episodes,
            "steps": self.steps, "successful": self.successful, "demo_success_rate": self.demo_success_rate,
            "attempts": self.attempts, "expert_success_rate": self.expert_success_rate,
            "complete": self.complete, "splits": self.splits, "uncommitted": self.uncommitted,
            "mean_length": self.mean_length,
        }


def _open(path: str | os.PathLike, mode: str = "r") -> h5py.File:
    path = Path(path)
    if mode == "r" and not path.exists():
        raise UsageError(f"no such file: {path}")
    try:
        return h5py.File(path, mode)
    except OSError as exc:
        raise DataError(f"{path}: not a readable HDF5 file (truncated or corrupt?): {exc}") from None


def _demo_names(data: h5py.Group, committed: bool = True) -> list[str]:
    names = [n for n in data.keys() if n.startswith("demo_")]
    names = [n for n in names if bool(data[n].attrs.get("committed", 0)) == committed]
    return sorted(names, key=lambda n: int(n.split("_")[1]))


class DemoWriter:
    """Appends episodes to a demo file, one committed group at a time (see module docstring)."""

    def __init__(self, path: str | os.PathLike, env_args: dict[str, Any], *, resume: bool = False,
                 overwrite: bool = False) -> None:
        self.path = Path(path)
        if self.path.exists() and not (resume or overwrite):
            raise UsageError(f"{self.path} exists; pass --resume to continue it or --overwrite to replace it")
        if self.path.exists() and resume:
            self.f = _open(self.path, "a")
            if "data" not in self.f:
                raise DataError(f"{self.path}: not a PEAR demo file (no /data group)")
            old = json.loads(self.f["data"].attrs["env_args"])
            if old != env_args:
                self.f.close()
                raise UsageError(f"cannot resume {self.path}: it was collected with {old}, not {env_args}")
            for name in _demo_names(self.f["data"], committed=False):
                del self.f["data"][name]
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self.path.exists():
                self.path.unlink()
            self.f = h5py.File(self.path, "w")
            self.f.attrs["pear_format_version"] = FORMAT_VERSION
            data = self.f.create_group("data")
            data.attrs.update(total=0, num_demos=0, attempts=0, env_args=json.dumps(env_args), complete=0)
            mask = self.f.create_group("mask")
            for s in SPLITS:
                mask.create_dataset(s, data=np.array([], dtype="S16"), maxshape=(None,))
            self.f.flush()
        self.data = self.f["data"]

    @property
    def num_demos(self) -> int:
        return int(self.data.attrs["num_demos"])

    @property
    def attempts(self) -> int:
        return int(self.data.attrs["attempts"])

    def append(self, ep: Episode | None) -> None:
        """Commit one attempt: write its episode (or nothing, for a dropped attempt) and flush."""
        if ep is not None:
            self._write_group(ep)
        self.data.attrs["attempts"] = self.attempts + 1
        self.f.flush()

    def _write_group(self, ep: Episode) -> None:
        n = len(ep)
        name = f"demo_{self.num_demos}"
        if name in self.data:  # leftover of an interrupted write
            del self.data[name]
        g = self.data.create_group(name)
        g.create_dataset("actions", data=np.asarray(ep.actions, dtype=np.float32))
        g.create_dataset("rewards", data=np.asarray(ep.rewards, dtype=np.float64))
        g.create_dataset("dones", data=np.asarray(ep.dones, dtype=np.uint8))
        g.create_dataset("successes", data=np.asarray(ep.successes, dtype=np.uint8))
        g.create_dataset("states", data=np.asarray(ep.states, dtype=np.float64))
        for group_name, obs in (("obs", ep.obs), ("next_obs", ep.next_obs)):
            og = g.create_group(group_name)
            for key in OBS_KEYS:
                og.create_dataset(key, data=np.asarray(obs[key], dtype=np.float64))
        g.attrs.update(num_samples=n, split=ep.split, config_index=ep.config_index, seed=ep.seed,
                       success=int(ep.success), unstable=int(ep.unstable))
        g.attrs["committed"] = 1
        self.data.attrs["total"] = int(self.data.attrs["total"]) + n
        self.data.attrs["num_demos"] = self.num_demos + 1
        mask = self.f["mask"][ep.split]
        mask.resize((mask.shape[0] + 1,))
        mask[-1] = name.encode()

    def mark_complete(self) -> None:
        self.data.attrs["complete"] = 1
        self.f.flush()

    def close(self) -> None:
        if self.f.id.valid:
            self.f.close()

    def __enter__(self) -> "DemoWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: every array of a demo group, as h5py paths inside the group
ARRAY_KEYS = ("actions", "rewards", "dones", "successes", "states",
              *(f"{grp}/{k}" for grp in ("obs", "next_obs") for k in OBS_KEYS))


def _load_arrays(g: h5py.Group) -> dict[str, np.ndarray]:
    """Read each array of a demo group once (checks and Episode share them)."""
    return {k: g[k][()] for k in ARRAY_KEYS}


def _episode(arrays: dict[str, np.ndarray], attrs: Any, env_id: str) -> Episode:
    return Episode(
        obs={k: arrays[f"obs/{k}"] for k in OBS_KEYS}, next_obs={k: arrays[f"next_obs/{k}"] for k in OBS_KEYS},
        actions=arrays["actions"], rewards=arrays["rewards"], dones=arrays["dones"],
        successes=arrays["successes"], states=arrays["states"],
        success=bool(attrs["success"]), split=str(attrs["split"]),
        config_index=int(attrs["config_index"]), seed=int(attrs["seed"]), env_id=env_id,
        unstable=bool(attrs.get("unstable", 0)),
    )


def iter_demos(path: str | os.PathLike, *, split: str | None = None) -> Iterator[Episode]:
    """Yield the committed demos of a file (optionally one split), in order."""
    if split is not None and split not in SPLITS:
        raise UsageError(f"split must be one of {SPLITS}, got {split!r}")
    with _open(path) as f:
        env_id = _env_args(f, path).get("env_id", "")
        try:
            for name in _demo_names(f["data"]):
                g = f["data"][name]
                if split is None or g.attrs["split"] == split:
                    yield _episode(_load_arrays(g), g.attrs, env_id)
        except (KeyError, OSError) as exc:
            raise DataError(f"{path}: unreadable demo ({exc})") from None


def read_demos(path: str | os.PathLike, *, split: str | None = None) -> list[Episode]:
    """All committed demos of a file, validated for shape and finiteness; the project's one reader.

    One pass over the file: each demo's arrays are read once, checked, and kept."""
    if split is not None and split not in SPLITS:
        raise UsageError(f"split must be one of {SPLITS}, got {split!r}")
    report, episodes = _scan(path, keep=True)
    if report.errors:
        raise DataError(f"{path}: {report.errors[0]}")
    return [ep for ep in episodes if split is None or ep.split == split]


def read_env_args(path: str | os.PathLike) -> dict[str, Any]:
    with _open(path) as f:
        return _env_args(f, path)


def _env_args(f: h5py.File, path: str | os.PathLike) -> dict[str, Any]:
    if "data" not in f or "env_args" not in f["data"].attrs:
        raise DataError(f"{path}: not a PEAR demo file (no /data group with env_args)")
    try:
        return json.loads(f["data"].attrs["env_args"])
    except (json.JSONDecodeError, TypeError) as exc:
        raise DataError(f"{path}: env_args is not valid JSON ({exc})") from None


@dataclass
class ValidationReport:
    info: DatasetInfo | None
    errors: list[str]
    notes: list[str]

    @property
    def ok(self) -> bool:
        return not self.errors


def validate(path: str | os.PathLike) -> ValidationReport:
    """Check a demo file end to end: structure, shapes, dtypes, finiteness, counters and masks."""
    return _scan(path, keep=False)[0]


def _scan(path: str | os.PathLike, keep: bool) -> tuple[ValidationReport, list[Episode]]:
    """Validate every committed demo; with ``keep``, also return them as Episodes (arrays read once)."""
    episodes: list[Episode] = []
    errors: list[str] = []
    notes: list[str] = []
    with _open(path) as f:
        if f.attrs.get("pear_format_version") != FORMAT_VERSION:
            errors.append(f"pear_format_version is {f.attrs.get('pear_format_version')!r}, expected {FORMAT_VERSION}")
        env_args = _env_args(f, path)
        data = f["data"]
        names = _demo_names(data)
        uncommitted = len(_demo_names(data, committed=False))
        if uncommitted:
            notes.append(f"{uncommitted} uncommitted demo group(s) from an interrupted write (ignored; --resume removes them)")
        dims: dict[str, tuple[int, ...]] = {}
        steps = successful = 0
        lengths: list[int] = []
        splits = {s: 0 for s in SPLITS}
        for name in names:
            g = data[name]
            try:
                arrays = _load_arrays(g)
            except (KeyError, OSError) as exc:
                errors.append(f"{name}: unreadable ({exc})")
                continue
            demo_errors = _check_demo(arrays, int(g.attrs.get("num_samples", -1)), dims)
            errors.extend(f"{name}: {e}" for e in demo_errors)
            if keep and not demo_errors:
                episodes.append(_episode(arrays, g.attrs, env_args.get("env_id", "")))
            n = int(g.attrs.get("num_samples", -1))
            steps += n
            lengths.append(n)
            successful += int(bool(g.attrs.get("success", 0)))
            split = str(g.attrs.get("split", ""))
            if split not in splits:
                errors.append(f"{name}: unknown split {split!r}")
            else:
                splits[split] += 1
        if int(data.attrs.get("total", -1)) != steps:
            errors.append(f"data.attrs['total'] = {data.attrs.get('total')} but the demos hold {steps} steps")
        if int(data.attrs.get("num_demos", -1)) != len(names):
            errors.append(f"data.attrs['num_demos'] = {data.attrs.get('num_demos')} but {len(names)} demos are committed")
        if "mask" not in f:
            errors.append("no /mask group")
        else:
            for s in SPLITS:
                listed = sorted(x.decode() for x in f["mask"][s][()]) if s in f["mask"] else None
                expected = sorted(n for n in names if data[n].attrs.get("split") == s)
                if listed != expected:
                    errors.append(f"mask/{s} lists {listed} but the demos of that split are {expected}")
        attempts = int(data.attrs.get("attempts", 0))
        if attempts < len(names):
            errors.append(f"attempts = {attempts} is less than the {len(names)} demos")
        info = DatasetInfo(
            path=str(path), env_id=env_args.get("env_id", ""), env_args=env_args, episodes=len(names),
            steps=steps, successful=successful, attempts=attempts, complete=bool(data.attrs.get("complete", 0)),
            splits=splits, uncommitted=uncommitted, mean_length=float(np.mean(lengths)) if lengths else 0.0,
        )
        if not info.complete:
            notes.append("collection did not finish (resume it with `pear collect ... --resume`)")
    return ValidationReport(info, errors, notes), episodes


def _check_demo(arrays: dict[str, np.ndarray], n: int, dims: dict[str, tuple[int, ...]]) -> list[str]:
    """Errors of one demo's arrays; ``dims`` carries per-array trailing shapes across demos."""
    errs: list[str] = []
    for key, a in arrays.items():
        if a.shape[:1] != (n,):
            errs.append(f"{key} has {a.shape[0] if a.shape else 0} rows, num_samples is {n}")
            continue
        tail, dim_key = a.shape[1:], key.split("/")[-1]  # obs/x and next_obs/x share one shape
        if dims.setdefault(dim_key, tail) != tail:
            errs.append(f"{key} has shape {a.shape}, other demos have (N, *{dims[dim_key]})")
        if a.dtype.kind not in "fiub":
            errs.append(f"{key} has dtype {a.dtype}")
        elif a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            errs.append(f"{key} contains NaN or inf")
    if errs:
        return errs
    if n > 0:
        if not np.array_equal(arrays["obs/observation"][1:], arrays["next_obs/observation"][:-1]):
            errs.append("obs[t+1] != next_obs[t]: steps are not contiguous")
        if int(arrays["dones"][-1]) != 1:
            errs.append("the last step is not marked done")
    return errs
