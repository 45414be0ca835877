"""Demonstrations in HDF5, robomimic layout plus PEAR's extras; the one reader of the project.

Layout (``pear_format_version`` 1)::

    /                     attrs: pear_format_version
    /data                 attrs: total (steps), num_demos, attempts, env_args (JSON), complete
    /data/demo_<i>/       attrs: num_samples, split, config_index, seed, success, committed, noisy
        actions (N, A) float32   rewards (N,)   dones (N,) uint8   successes (N,) uint8
        states (N, D)            mj_getState(mjSTATE_INTEGRATION) before each action
        obs/<key> (N, d)         next_obs/<key> (N, d)      keys: observation, achieved_goal, desired_goal
    /mask/<split>         names of the committed demos of each split (train / valid / test)

Crash safety: a demo group gets ``committed = 1`` only after all its datasets are written; then the
counters and masks are updated and the file is flushed. A ``kill -9`` therefore leaves at most one
uncommitted group, which every reader ignores and ``DemoWriter(resume=True)`` deletes.

Outputs (pear.outputs): the writer holds the file's lock while it writes, so a second writer gets one line.
A new file is written in place (so that a killed collection keeps its episodes); replacing an existing one
(``overwrite``), or any file written with ``atomic=True``, is built under a temporary name and renamed into
place when the writer closes, so the old file survives a crash. ``resume`` refuses a file that fails
:func:`validate`.

Validation checks the shapes against the environment the file names (``pear.envs.facts``) where that env
is installed, and notes demos that repeat a configuration (same split and index) of an earlier demo.
"""

from __future__ import annotations

import errno
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import h5py
import numpy as np

from pear.errors import DataError, PearError, SystemRefused, UsageError, one_line, os_errno, os_error
from pear.outputs import OutputLock, remove, remove_stale, temp_path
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
    #: the expert's actions were perturbed (``pear collect --noisy-share``): a sub-optimal demo
    noisy: bool = False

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
    #: demos whose (split, configuration index) an earlier demo already has: no new scene
    duplicates: int = 0
    #: successful demos of the train split (what training imitates)
    successful_train: int = 0
    #: demos collected with noisy expert actions (the share of attempts is asked for; the share kept shows here);
    #: None for a noisy collection written before demos carried the flag
    noisy: int | None = 0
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
            "mean_length": self.mean_length, "duplicates": self.duplicates, "noisy": self.noisy,
        }


#: what h5py and numpy raise on a damaged file (besides OSError): readers turn them into DataError
READ_ERRORS = (OSError, KeyError, ValueError, TypeError, RuntimeError, AttributeError, IndexError, UnicodeDecodeError,
               OverflowError)
#: errno of an open that the system refused (not a damaged file)
_REFUSED = (errno.EACCES, errno.EPERM, errno.EISDIR, errno.ENOTDIR, errno.EMFILE, errno.ENFILE)


def _open(path: str | os.PathLike, mode: str = "r") -> h5py.File:
    path = Path(path)
    if mode == "r" and not path.exists():
        raise UsageError(f"no such file: {path}")
    if path.is_dir():
        raise SystemRefused(f"{path} is a folder, not a demo file")
    try:
        return h5py.File(path, mode)
    except OSError as exc:
        if os_errno(exc) in _REFUSED or (mode != "r" and os_errno(exc) is not None):
            raise os_error(exc, path) from None
        raise DataError(one_line(f"{path}: not a readable HDF5 file (truncated or corrupt?): {exc}")) from None
    except READ_ERRORS as exc:
        raise DataError(one_line(f"{path}: not a readable HDF5 file: {exc}")) from None


def _committed(g: Any) -> bool:
    try:
        return bool(int(np.asarray(g.attrs.get("committed", 0)).reshape(-1)[0]))
    except (ValueError, TypeError, IndexError):
        return False


def _demo_names(data: h5py.Group, committed: bool = True) -> list[str]:
    names = [n for n in data.keys() if n.startswith("demo_") and n[5:].isdigit() and isinstance(data[n], h5py.Group)]
    names = [n for n in names if _committed(data[n]) == committed]
    return sorted(names, key=lambda n: int(n.split("_")[1]))


class DemoWriter:
    """Appends episodes to a demo file, one committed group at a time (see module docstring).

    ``resume`` continues an existing file (which must pass :func:`validate`), ``overwrite`` replaces one
    (built under a temporary name, renamed into place on :meth:`close`); ``atomic`` builds even a new file
    that way (imports: an interrupted one leaves nothing at the target). The file's lock is held from
    here to :meth:`close` / :meth:`abort` (a second writer: :class:`~pear.errors.Busy`); ``lock=False`` for
    a temporary path whose caller holds the lock of the target it will rename it to."""

    def __init__(self, path: str | os.PathLike, env_args: dict[str, Any], *, resume: bool = False,
                 overwrite: bool = False, atomic: bool = False, lock: bool = True) -> None:
        self.path = Path(path)
        exists = self.path.exists()
        if exists and self.path.is_dir():
            raise SystemRefused(f"{self.path} is a folder; a demo file is meant")
        if exists and not (resume or overwrite):
            raise UsageError(f"{self.path} exists; pass --resume to continue it or --overwrite to replace it")
        self._lock: OutputLock | None = OutputLock(self.path).acquire() if lock else None
        self.f: h5py.File | None = None
        self.write_path = self.path
        self._new_in_place = False  # a new file written in place: removed again if nothing is committed
        self._committed = 0
        try:
            if lock:
                remove_stale(self.path)
            if self.path.exists() and resume:
                self._open_for_resume(env_args)
            else:
                if self.path.exists() or atomic:
                    self.write_path = temp_path(self.path)
                self._create(env_args)
        except BaseException as exc:
            self.abort()
            if isinstance(exc, OSError) or (isinstance(exc, RuntimeError) and os_errno(exc)):
                raise os_error(exc, self.path) from None
            raise
        self.data = self.f["data"]

    def _open_for_resume(self, env_args: dict[str, Any]) -> None:
        report = validate(self.path)
        if report.errors:
            raise DataError(f"cannot resume {self.path}: {report.errors[0]} ({len(report.errors)} problem(s); see "
                            "`pear dataset validate`; --overwrite starts a new file)")
        old = read_env_args(self.path)
        if old != env_args:
            raise UsageError(f"cannot resume {self.path}: it was collected with {old}, not {env_args}")
        self.f = _open(self.path, "a")
        for name in _demo_names(self.f["data"], committed=False):
            del self.f["data"][name]

    def _create(self, env_args: dict[str, Any]) -> None:
        self.write_path.parent.mkdir(parents=True, exist_ok=True)
        self._new_in_place = self.write_path == self.path
        self.f = h5py.File(self.write_path, "w")
        self.f.attrs["pear_format_version"] = FORMAT_VERSION
        data = self.f.create_group("data")
        data.attrs.update(total=0, num_demos=0, attempts=0, env_args=json.dumps(env_args), complete=0)
        mask = self.f.create_group("mask")
        for s in SPLITS:
            mask.create_dataset(s, data=np.array([], dtype="S16"), maxshape=(None,))
        self.f.flush()

    @property
    def num_demos(self) -> int:
        return int(self.data.attrs["num_demos"])

    @property
    def attempts(self) -> int:
        return int(self.data.attrs["attempts"])

    def append(self, ep: Episode | None) -> None:
        """Commit one attempt: write its episode (or nothing, for a dropped attempt) and flush."""
        try:
            if ep is not None:
                self._write_group(ep)
            self.data.attrs["attempts"] = self.attempts + 1
            self.f.flush()
            self._committed += 1
        except (OSError, RuntimeError) as exc:  # a full disk, a file system gone read-only (h5py: either)
            if isinstance(exc, RuntimeError) and not os_errno(exc):
                raise
            raise os_error(exc, self.path) from None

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
                       success=int(ep.success), unstable=int(ep.unstable), noisy=int(ep.noisy))
        g.attrs["committed"] = 1
        self.data.attrs["total"] = int(self.data.attrs["total"]) + n
        self.data.attrs["num_demos"] = self.num_demos + 1
        mask = self.f["mask"][ep.split]
        mask.resize((mask.shape[0] + 1,))
        mask[-1] = name.encode()

    def mark_complete(self) -> None:
        try:
            self.data.attrs["complete"] = 1
            self.f.flush()
        except (OSError, RuntimeError) as exc:
            if isinstance(exc, RuntimeError) and not os_errno(exc):
                raise
            raise os_error(exc, self.path) from None

    def close(self) -> None:
        """Finish: close the file, rename a temporary build into place, let go of the lock."""
        try:
            if self.f is not None and self.f.id.valid:
                self.f.close()
            if self.write_path != self.path and self.write_path.exists():
                os.replace(self.write_path, self.path)
        except (OSError, RuntimeError) as exc:
            self.abort()
            if isinstance(exc, RuntimeError) and not os_errno(exc):
                raise
            raise os_error(exc, self.path) from None
        finally:
            self._release()

    def abort(self) -> None:
        """Stop after a failure: a temporary build is deleted (an existing file stays as it was); a new
        file written in place keeps its committed episodes (``--resume`` continues it), and is deleted
        if it has none."""
        try:
            if self.f is not None and self.f.id.valid:
                self.f.close()
        except (OSError, RuntimeError):
            pass
        finally:
            if self.write_path != self.path or (self._new_in_place and not self._committed):
                remove(self.write_path)
            self._release()

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __enter__(self) -> "DemoWriter":
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


#: every array of a demo group, as h5py paths inside the group
ARRAY_KEYS = ("actions", "rewards", "dones", "successes", "states",
              *(f"{grp}/{k}" for grp in ("obs", "next_obs") for k in OBS_KEYS))


def _load_arrays(g: h5py.Group) -> dict[str, np.ndarray]:
    """Read each array of a demo group once (checks and Episode share them)."""
    return {k: np.asarray(g[k][()]) for k in ARRAY_KEYS}


def _text(value: Any) -> str:
    return value.decode(errors="replace") if isinstance(value, bytes) else str(value)


def _episode(arrays: dict[str, np.ndarray], attrs: dict[str, Any], env_id: str) -> Episode:
    return Episode(
        obs={k: arrays[f"obs/{k}"] for k in OBS_KEYS}, next_obs={k: arrays[f"next_obs/{k}"] for k in OBS_KEYS},
        actions=arrays["actions"], rewards=arrays["rewards"], dones=arrays["dones"],
        successes=arrays["successes"], states=arrays["states"],
        success=bool(attrs["success"]), split=attrs["split"],
        config_index=attrs["config_index"], seed=attrs["seed"], env_id=env_id, unstable=bool(attrs["unstable"]),
        noisy=bool(attrs["noisy"]),
    )


def _integer(value: Any) -> int:
    """An attribute that must hold one integer (numpy scalars and 1-element arrays included)."""
    a = np.asarray(value)
    if a.size != 1 or a.dtype.kind not in "iub":
        raise ValueError(f"{value!r} is not an integer")
    return int(a.reshape(-1)[0])


def _demo_attrs(g: h5py.Group) -> tuple[dict[str, Any], list[str]]:
    """A demo group's attributes, checked: (values, errors)."""
    values: dict[str, Any] = {}
    errs: list[str] = []
    for key, lo in (("num_samples", 1), ("config_index", -1), ("seed", None), ("success", 0), ("unstable", 0),
                    ("noisy", 0)):
        if key not in g.attrs and key in ("unstable", "noisy"):  # files written before these flags existed
            values[key] = 0
            continue
        try:
            v = _integer(g.attrs[key])
            if lo is not None and v < lo:
                raise ValueError(f"{v} is below {lo}")
            if key in ("success", "unstable", "noisy") and v > 1:
                raise ValueError(f"{v} is not 0 or 1")
            values[key] = v
        except (KeyError, ValueError, TypeError, OSError) as exc:
            errs.append(f"attribute {key}: {'missing' if isinstance(exc, KeyError) else exc}")
    split = _text(g.attrs.get("split", ""))
    if split not in SPLITS:
        errs.append(f"unknown split {split!r}")
    values["split"] = split
    return values, errs


def iter_demos(path: str | os.PathLike, *, split: str | None = None) -> Iterator[Episode]:
    """Yield the committed demos of a file (optionally one split), in order; the file must pass
    :func:`validate` (one pass to check, one to yield, so that memory holds one demo at a time)."""
    if split is not None and split not in SPLITS:
        raise UsageError(f"split must be one of {SPLITS}, got {split!r}")
    report = validate(path)
    if report.errors:
        raise DataError(f"{path}: {report.errors[0]}")
    with _open(path) as f:
        env_id = str(_env_args(f, path).get("env_id", ""))
        try:
            for name in _demo_names(f["data"]):
                g = f["data"][name]
                attrs, _ = _demo_attrs(g)
                if split is None or attrs["split"] == split:
                    yield _episode(_load_arrays(g), attrs, env_id)
        except READ_ERRORS as exc:
            raise DataError(one_line(f"{path}: unreadable demo ({exc})")) from None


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
    try:
        if "data" not in f or not isinstance(f["data"], h5py.Group) or "env_args" not in f["data"].attrs:
            raise DataError(f"{path}: not a PEAR demo file (no /data group with env_args)")
        args = json.loads(_text(f["data"].attrs["env_args"]))
    except (json.JSONDecodeError, TypeError, ValueError) as exc:
        raise DataError(one_line(f"{path}: env_args is not valid JSON ({exc})")) from None
    except (OSError, KeyError, RuntimeError) as exc:
        raise DataError(one_line(f"{path}: unreadable ({exc})")) from None
    if not isinstance(args, dict) or not isinstance(args.get("env_kwargs", {}), dict):
        raise DataError(f"{path}: env_args is {args!r}, not a JSON object with env_kwargs options")
    return args


@dataclass
class ValidationReport:
    info: DatasetInfo | None
    errors: list[str]
    notes: list[str]

    @property
    def ok(self) -> bool:
        return not self.errors


def validate(path: str | os.PathLike) -> ValidationReport:
    """Check a demo file end to end: structure, attributes, shapes (also against the env the file names),
    dtypes, finiteness, counters and masks; note repeated configurations."""
    return _scan(path, keep=False)[0]


def validated(path: str | os.PathLike) -> ValidationReport:
    """:func:`validate` for a reader that needs a valid file: DataError naming the first problem."""
    report = validate(path)
    if report.errors:
        raise DataError(f"{path}: {report.errors[0]} ({len(report.errors)} problem(s); see `pear dataset validate`)")
    return report


def describe(path: str | os.PathLike) -> dict[str, Any]:
    """What ``pear dataset info --json`` prints (counts, splits, the collection settings in ``env_args``,
    notes); a run folder keeps it as ``demos.json``. DataError naming the first problem of an invalid file."""
    report = validated(path)
    return report.info.to_dict() | {"notes": report.notes}


def _scan(path: str | os.PathLike, keep: bool) -> tuple[ValidationReport, list[Episode]]:
    """Validate every committed demo; with ``keep``, also return them as Episodes (arrays read once)."""
    with _open(path) as f:
        try:
            return _scan_file(f, path, keep)
        except PearError:
            raise
        except READ_ERRORS as exc:  # h5py and numpy on a damaged file: one line, never a traceback
            raise DataError(one_line(f"{path}: unreadable ({type(exc).__name__}: {exc})")) from None


def env_shapes(env_args: dict[str, Any]) -> tuple[dict[str, tuple[int, ...]] | None, str | None]:
    """(the per-step shapes of the env a file names, None) where that env is installed here; else (None, why)."""
    try:
        import pear.envs
    except ImportError:
        return None, "pear.envs cannot be imported here: shapes are not checked against the env"

    name = env_args.get("env_id") or env_args.get("env_name") or ""
    if not isinstance(name, str) or not name or ":" in name:
        return None, "the file names no installed environment: shapes are not checked against one"
    try:
        entry = pear.envs.resolve(name)
    except UsageError:
        return None, f"env {name!r} is not installed here: shapes are not checked against it"
    try:
        pear.envs.env_class(entry.name)
    except (ImportError, UsageError):  # an interpreter without the simulator (LeRobot's venv)
        return None, f"env {name!r} cannot be made here (no simulator): shapes are not checked against it"
    return pear.envs.facts(entry.name, env_args.get("env_kwargs") or {}), None


#: the env fact each demo array's trailing shape must equal (the arrays learning reads; the MuJoCo states
#: only replay needs, and their size may differ between MuJoCo versions: a mismatch there is a note)
_ENV_FACT = {"actions": "action", **{f"{g}/{k}": k for g in ("obs", "next_obs") for k in OBS_KEYS}}
_ONE_D = ("rewards", "dones", "successes")


def _scan_file(f: h5py.File, path: str | os.PathLike, keep: bool) -> tuple[ValidationReport, list[Episode]]:
    episodes: list[Episode] = []
    errors: list[str] = []
    notes: list[str] = []
    if f.attrs.get("pear_format_version") != FORMAT_VERSION:
        errors.append(f"pear_format_version is {f.attrs.get('pear_format_version')!r}, expected {FORMAT_VERSION}")
    env_args = _env_args(f, path)
    try:
        shapes, why = env_shapes(env_args)
    except UsageError as exc:
        shapes, why = None, None
        errors.append(f"env_args: {exc}")
    if why:
        notes.append(why)
    data = f["data"]
    names = _demo_names(data)
    uncommitted = len(_demo_names(data, committed=False))
    if uncommitted:
        notes.append(f"{uncommitted} uncommitted demo group(s) from an interrupted write (ignored; --resume removes them)")
    dims: dict[str, tuple[int, ...]] = {}
    steps = successful = successful_train = noisy = unflagged = 0
    lengths: list[int] = []
    splits = {s: 0 for s in SPLITS}
    seen: dict[tuple[str, int], str] = {}
    repeats: list[str] = []
    for name in names:
        g = data[name]
        attrs, attr_errors = _demo_attrs(g)
        errors.extend(f"{name}: {e}" for e in attr_errors)
        try:
            arrays = _load_arrays(g)
        except READ_ERRORS as exc:
            errors.append(one_line(f"{name}: unreadable ({exc})"))
            continue
        n = attrs.get("num_samples", -1)
        demo_errors = _check_demo(arrays, n, dims, shapes)
        errors.extend(f"{name}: {e}" for e in demo_errors)
        if attr_errors or demo_errors:
            continue
        if keep:
            episodes.append(_episode(arrays, attrs, str(env_args.get("env_id", ""))))
        steps += n
        lengths.append(n)
        successful += attrs["success"]
        successful_train += attrs["success"] and attrs["split"] == "train"
        noisy += attrs["noisy"]
        unflagged += "noisy" not in g.attrs
        splits[attrs["split"]] += 1
        where = (attrs["split"], attrs["config_index"])
        if where[1] >= 0 and where in seen:
            repeats.append(f"{name} ({where[0]} {where[1]}, as {seen[where]})")
        seen.setdefault(where, name)
    if not errors:  # counters and masks are only worth comparing with intact demos
        if _attr_int(data, "total") != steps:
            errors.append(f"data.attrs['total'] = {data.attrs.get('total')!r} but the demos hold {steps} steps")
        if _attr_int(data, "num_demos") != len(names):
            errors.append(f"data.attrs['num_demos'] = {data.attrs.get('num_demos')!r} but {len(names)} demos are "
                          "committed")
        if "mask" not in f or not isinstance(f["mask"], h5py.Group):
            errors.append("no /mask group")
        else:
            for s in SPLITS:
                ds = f["mask"].get(s)
                listed = sorted(_text(x) for x in np.asarray(ds[()]).reshape(-1)) if isinstance(ds, h5py.Dataset) \
                    else None
                expected = sorted(n for n in names if _text(data[n].attrs.get("split")) == s)
                if listed != expected:
                    errors.append(f"mask/{s} lists {listed} but the demos of that split are {expected}")
    attempts = _attr_int(data, "attempts")
    if attempts is None or attempts < len(names):
        errors.append(f"attempts = {data.attrs.get('attempts')!r} is less than the {len(names)} demos")
    if shapes and "state" in shapes and "states" in dims and dims["states"] != tuple(shapes["state"]):
        notes.append(f"states have {dims['states'][0] if dims['states'] else 0} columns, the env's MuJoCo state "
                     f"here has {shapes['state'][0] if shapes['state'] else 0} (another MuJoCo version?): replaying "
                     "the demos from their states needs the version they were collected with")
    if repeats:
        notes.append(f"{len(repeats)} demo(s) repeat the configuration of an earlier demo, so add no new scene: "
                     + ", ".join(repeats[:3]) + (" ..." if len(repeats) > 3 else ""))
    if unflagged and env_args.get("noisy_share"):
        noisy = None
        notes.append("the demos do not record which had noisy actions (written before they carried the flag)")
    complete = _attr_int(data, "complete")
    info = DatasetInfo(
        path=str(path), env_id=str(env_args.get("env_id", "")), env_args=env_args, episodes=len(names),
        steps=steps, successful=successful, attempts=attempts or 0, complete=bool(complete), splits=splits,
        uncommitted=uncommitted, mean_length=float(np.mean(lengths)) if lengths else 0.0, duplicates=len(repeats),
        successful_train=successful_train, noisy=noisy, extra={"shapes": {k: tuple(v) for k, v in dims.items()}},
    )
    if not info.complete:
        notes.append("collection did not finish (resume it with `pear collect ... --resume`)")
    return ValidationReport(info, errors, notes), episodes


def _attr_int(obj: Any, key: str) -> int | None:
    try:
        return _integer(obj.attrs[key])
    except (KeyError, ValueError, TypeError, OSError):
        return None


def _check_demo(arrays: dict[str, np.ndarray], n: int, dims: dict[str, tuple[int, ...]],
                shapes: dict[str, tuple[int, ...]] | None = None) -> list[str]:
    """Errors of one demo's arrays; ``dims`` carries per-array trailing shapes across demos; ``shapes`` are
    the env's (:func:`env_shapes`), where known."""
    errs: list[str] = []
    for key, a in arrays.items():
        if a.shape[:1] != (n,):
            errs.append(f"{key} has {a.shape[0] if a.shape else 0} rows, num_samples is {n}")
            continue
        if a.ndim != (1 if key in _ONE_D else 2):
            errs.append(f"{key} has shape {a.shape}, expected (N{', d' if key not in _ONE_D else ''})")
            continue
        tail, dim_key = a.shape[1:], key.split("/")[-1]  # obs/x and next_obs/x share one shape
        if dims.setdefault(dim_key, tail) != tail:
            errs.append(f"{key} has shape {a.shape}, other demos have (N, *{dims[dim_key]})")
        fact = _ENV_FACT.get(key)
        if shapes and fact in shapes and tail != tuple(shapes[fact]):
            errs.append(f"{key} has {tail[0] if tail else 0} columns, the env's {fact.replace('_', ' ')} has "
                        f"{shapes[fact][0] if shapes[fact] else 0}")
        if a.dtype.kind not in "fiub":
            errs.append(f"{key} has dtype {a.dtype}")
        elif a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            errs.append(f"{key} contains NaN or inf")
    if errs:
        return errs
    if arrays["obs/achieved_goal"].shape[1:] != arrays["obs/desired_goal"].shape[1:]:
        errs.append(f"achieved_goal has shape {arrays['obs/achieved_goal'].shape[1:]}, desired_goal "
                    f"{arrays['obs/desired_goal'].shape[1:]}")
    if n > 0:
        for k in OBS_KEYS:
            if not np.array_equal(arrays[f"obs/{k}"][1:], arrays[f"next_obs/{k}"][:-1]):
                errs.append(f"obs[t+1] != next_obs[t] ({k}): steps are not contiguous")
                break
        if int(arrays["dones"][-1]) != 1:
            errs.append("the last step is not marked done")
    return errs
