"""The one rule for every file or folder a command writes.

- An existing output is refused unless the command was given ``--overwrite``; an output that is one of the
  command's inputs (or, for a folder, holds one) is always refused.
- The output is written under a temporary name beside it, hidden and carrying the writer's pid
  (``.NAME.PID.tmp``), and renamed into place only when complete; on failure the temporary is removed.
  A folder that is replaced moves aside first and is deleted after the new one is in place.
- While it writes, the writer holds an exclusive lock (``.NAME.lock`` beside the output, a ``filelock``
  lock): a second writer of the same output gets one line (:class:`~pear.errors.Busy`, exit code 4)
  instead of writing over the first. The operating system drops the lock of a killed process.
- A ``kill -9`` cannot clean up; the next writer of the same output removes the temporaries whose writer
  is dead (:func:`remove_stale`).
- Failures of the file system become one-line errors naming the path (:func:`pear.errors.os_error`);
  a writer that reports a full disk as something else (``torch.save`` raises RuntimeError) is translated
  by :func:`write_failure`.

The demo file is the one exception to "renamed into place": a new one is written in place, episode by
episode, so that a killed collection keeps its episodes (pear.data.hdf5.DemoWriter); it holds the lock
all the same, and replacing an existing file (``--overwrite``) builds the new one under a temporary name.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path
from typing import Iterable, Iterator

from filelock import FileLock, Timeout

from pear.errors import Busy, PearError, SystemRefused, UsageError, os_errno, os_error

TMP = ".tmp"
#: suffix of the temporaries of earlier versions (LeRobot and Minari exports), cleaned up the same way
LEGACY_TMP = ".partial"


def lock_path(path: str | os.PathLike) -> Path:
    path = Path(path)
    return path.parent / f".{path.name}.lock"


def temp_path(path: str | os.PathLike, tag: str = "") -> Path:
    """The hidden temporary name beside ``path`` that this process writes (``tag`` for a second one)."""
    path = Path(path)
    return path.parent / f".{path.name}.{os.getpid()}{tag}{TMP}"


def is_temporary(name: str) -> bool:
    return name.startswith(".") and (name.endswith(TMP) or name.endswith(LEGACY_TMP) or name.endswith(".lock"))


def same_path(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether two paths name the same file or folder (symbolic and hard links included)."""
    a, b = Path(a), Path(b)
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def _inside(child: Path, parent: Path) -> bool:
    try:
        child.resolve().relative_to(parent.resolve())
        return True
    except ValueError:
        return False


def check_output(path: str | os.PathLike, *, overwrite: bool = False, inputs: Iterable[str | os.PathLike] = (),
                 kind: str = "file", option: str = "--out") -> Path:
    """Refuse before any work: an output that is an input, an output of the wrong kind, an existing output
    without ``overwrite``. ``kind`` is ``file`` or ``dir``; ``inputs`` are the command's input paths."""
    path = Path(path)
    if str(path) in ("", "."):
        raise UsageError(f"{option} needs a path, got {str(path)!r}")
    for src in inputs:
        src = Path(src)
        if same_path(path, src):
            raise UsageError(f"{option} {path} is an input of this command; choose another path")
        if kind == "dir" and src.exists() and _inside(src, path):
            raise UsageError(f"{option} {path} holds an input of this command ({src}); choose another path")
    for parent in path.parents:  # a file where a folder of the path is meant
        if parent.exists() and not parent.is_dir():
            raise SystemRefused(f"{path}: {parent} is a file, not a folder")
    if path.exists() or path.is_symlink():
        if kind == "file" and path.is_dir():
            raise SystemRefused(f"{path} is a folder; {option} names a file")
        if kind == "dir" and not path.is_dir():
            raise SystemRefused(f"{path} is a file; {option} names a folder")
        if not overwrite:
            raise UsageError(f"{path} exists; pass --overwrite to replace it")
    return path


class OutputLock:
    """The exclusive lock of one output (re-entrant in one process); :class:`Busy` when another holds it."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.file = lock_path(self.path)
        self._lock: FileLock | None = None

    def acquire(self) -> "OutputLock":
        try:
            self.file.parent.mkdir(parents=True, exist_ok=True)
            self._lock = FileLock(self.file, timeout=0)
            self._lock.acquire()
        except Timeout:
            self._lock = None
            raise Busy(f"another pear process is writing {self.path} (it holds {self.file}); wait until it has "
                       "finished") from None
        except OSError as exc:  # the lock file cannot be made: the output could not be either
            self._lock = None
            raise os_error(exc, self.path) from None
        return self

    def release(self) -> None:
        if self._lock is not None:
            with contextlib.suppress(OSError):
                self._lock.release()
            self._lock = None

    @property
    def held(self) -> bool:
        return self._lock is not None and self._lock.is_locked

    def __enter__(self) -> "OutputLock":
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def is_busy(path: str | os.PathLike) -> bool:
    """Whether another process holds the lock of ``path`` right now (tries it and lets go at once)."""
    if not lock_path(path).exists():
        return False
    try:
        with OutputLock(path):
            return False
    except Busy:
        return True
    except PearError:
        return False


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def _owner(tmp: Path, name: str | None = None) -> int:
    """The pid in a temporary's name (``.NAME.PID[.TAG].tmp``; ``name`` is NAME where known), else the one an
    older export kept in ``owner.pid``, else 0 (no owner: stale)."""
    if name is not None and tmp.name.startswith(f".{name}."):
        token = tmp.name[len(name) + 2:].split(".", 1)[0]
        tokens = [token] if token.isdigit() else []
    else:
        tokens = [t for t in tmp.name.split(".")[2:-1] if t.isdigit()]
    if tokens:
        return int(tokens[-1] if name is None else tokens[0])
    with contextlib.suppress(OSError, ValueError):
        return int((tmp / "owner.pid").read_text())
    return 0


def remove(path: Path) -> None:
    """Delete a file or a folder tree, whichever it is; nothing if it is gone."""
    with contextlib.suppress(FileNotFoundError):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink()


def remove_stale(path: str | os.PathLike) -> list[Path]:
    """Delete the temporaries beside ``path`` that writers which died (``kill -9``) left; returns them."""
    path = Path(path)
    if not path.parent.is_dir():
        return []
    gone = []
    for pattern in (f".{path.name}.*{TMP}", f".{path.name}.*{LEGACY_TMP}"):
        for tmp in path.parent.glob(pattern):
            pid = _owner(tmp, path.name)
            if pid != os.getpid() and not (pid and _pid_alive(pid)):
                remove(tmp)
                gone.append(tmp)
    return gone


def remove_stale_in(folder: str | os.PathLike) -> list[Path]:
    """Delete every dead writer's temporary in ``folder`` (a run folder, whose files are replaced in place)."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    gone = []
    for tmp in folder.glob(f".*{TMP}"):
        pid = _owner(tmp)
        if pid != os.getpid() and not (pid and _pid_alive(pid)):
            remove(tmp)
            gone.append(tmp)
    return gone


def publish(tmp: Path, path: Path, merge: bool = False) -> None:
    """Rename a finished temporary into place; an existing folder moves aside first, then is deleted, or
    (``merge``) keeps its other files and gets each file of the temporary renamed over its own."""
    if merge and tmp.is_dir() and path.is_dir():
        for src in sorted(p for p in tmp.rglob("*") if not p.is_dir()):
            dest = path / src.relative_to(tmp)
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dest)
        remove(tmp)
    elif tmp.is_dir() and path.exists():
        old = temp_path(path, ".old")
        os.rename(path, old)
        try:
            os.rename(tmp, path)
        except OSError:
            os.rename(old, path)  # put the old one back: the output is never missing
            raise
        remove(old)
    else:
        os.replace(tmp, path)


def write_failure(exc: BaseException, path: str | os.PathLike) -> PearError:
    """A failed write as a one-line error. OSError keeps its reason; a writer that reports a full disk as
    something else (``torch.save``: RuntimeError "file write failed") is told apart by the free space left."""
    if isinstance(exc, PearError):
        return exc
    if isinstance(exc, OSError):
        return os_error(exc, _named(exc, Path(path)))
    folder = Path(path).parent
    try:
        st = os.statvfs(folder)
        free = st.f_bavail * st.f_frsize
    except OSError:
        free = -1
    if 0 <= free < 1 << 20:
        return SystemRefused(f"{path}: no space left on device ({free} bytes free)")
    return SystemRefused(f"cannot write {path}: " + " ".join(str(exc).split()))


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, *, overwrite: bool = False, inputs: Iterable[str | os.PathLike] = (),
                  kind: str = "file", option: str = "--out", lock: bool = True, merge: bool = False) -> Iterator[Path]:
    """Check, lock, hand out the temporary path to write, rename it into place when the block ends.

    ``with atomic_output(out, overwrite=o, inputs=[src]) as tmp: write(tmp)``. The checks of
    :func:`check_output` run before anything else and again once the lock is held (another writer may have
    finished meanwhile); on any failure the temporary is removed and an OSError becomes a one-line error.
    The block must create ``tmp`` (a file, or a folder for ``kind="dir"``). ``merge``: an existing folder
    keeps the files the new one does not have (each file of the new one replaces its own atomically)."""
    path = Path(path)
    inputs = list(inputs)
    check_output(path, overwrite=overwrite, inputs=inputs, kind=kind, option=option)
    held = OutputLock(path) if lock else contextlib.nullcontext()
    with held:
        check_output(path, overwrite=overwrite, inputs=inputs, kind=kind, option=option)
        remove_stale(path)
        tmp = temp_path(path)
        try:
            yield tmp
            if not (tmp.exists() or tmp.is_symlink()):
                raise PearError(f"nothing was written to {path}")
            publish(tmp, path, merge=merge)
        except BaseException as exc:
            remove(tmp)
            if isinstance(exc, OSError) or (isinstance(exc, RuntimeError) and os_errno(exc)):
                raise os_error(exc, _named(exc, path)) from None  # h5py reports a full disk as RuntimeError
            raise


def _named(exc: BaseException, fallback: Path) -> Path:
    """The path an OSError is about: its own file name unless that is one of our temporaries."""
    name = getattr(exc, "filename", None)
    return Path(name) if name and not is_temporary(Path(name).name) else fallback


def write_text(path: str | os.PathLike, text: str) -> None:
    """Replace a file of a folder this process owns (a run folder's config or metrics) atomically: a
    temporary beside it, renamed over it; the temporary is removed if the write fails."""
    path = Path(path)
    tmp = temp_path(path)
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except BaseException as exc:
        remove(tmp)
        if isinstance(exc, OSError):
            raise os_error(exc, _named(exc, path)) from None
        raise
