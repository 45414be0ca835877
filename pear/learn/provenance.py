"""Where a run came from: the code's revision, the library versions and the machine.

A result that cannot be traced to the code and the machine that produced it cannot be checked, and on
these CPUs the same seed reproduces bit for bit only on the same kind of machine. :func:`record` gives one
entry per start of a run (a resumed run gets one per start), which the trainer appends to the run
folder's ``provenance.json``.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

#: distributions whose versions decide a run's numbers
PACKAGES = ("pear-hrl", "torch", "mujoco", "gymnasium", "gymnasium-robotics", "numpy", "h5py")


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def git_state(root: Path | None = None) -> dict[str, Any]:
    """Revision of the source tree this package runs from, and whether tracked files differ from it
    (untracked files such as data and run folders do not count); ``None`` fields outside a git checkout."""
    root = root or Path(__file__).resolve().parent.parent
    rev = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain", "--untracked-files=no") if rev else None
    return {"revision": rev, "dirty": bool(status) if status is not None else None,
            "source": str(root)}


def versions() -> dict[str, str | None]:
    found: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = None
    return found


def cpu_model() -> str:
    """The CPU's model name as the kernel reports it (``platform.processor()`` is often empty on Linux)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def now() -> str:
    """The current UTC time, to the second, ISO 8601."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def record(threads: int, device: Any = "cpu") -> dict[str, Any]:
    """One provenance entry for a run starting now with ``threads`` torch threads, networks on ``device``."""
    import torch

    from pear.learn.device import describe

    return {
        "started": now(),
        "argv": list(sys.argv),
        "git": git_state(),
        "versions": versions(),
        "python": platform.python_version(),
        "machine": {"cpu": cpu_model(), "cpus": os.cpu_count(), "platform": platform.platform(),
                    "torch_threads": threads, "torch_bf16_native": _bf16(), "device": describe(torch.device(device))},
    }


def _bf16() -> bool:
    from pear.learn.sac import native_bf16
    return native_bf16()
