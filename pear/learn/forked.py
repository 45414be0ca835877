"""A function called in a forked child process, for grid evaluations that run while training goes on.

Evaluation changes nothing that training uses, so a copy of the process frozen at the fork computes what
the parent would have computed at that moment. Linux only: fork with torch's thread pools is not safe on
macOS, and Windows has no fork.
"""

from __future__ import annotations

import json
import os
import select
import signal
import sys
from typing import Any, Callable

import torch

from pear.errors import PearError


class ForkedCall:
    """``fn()`` in a forked child process, whose copy of the parent (agent and eval env included) is frozen
    at the fork: the parent trains on while the child evaluates on the other core, and the result, sent
    back as JSON, is what ``fn()`` would have returned in the parent at that moment. Linux only (fork with
    torch's thread pools is not safe on macOS, and Windows has no fork)."""

    available = sys.platform.startswith("linux")

    def __init__(self, fn: Callable[[], dict[str, Any]]) -> None:
        read, write = os.pipe()
        parent = os.getpid()
        self.pid = os.fork()
        if self.pid == 0:  # the child: never returns into the caller
            status = 1
            try:
                os.close(read)
                _die_with(parent)
                # lowest priority: the child takes the cycles the trainer leaves idle (env steps, acting), never
                # a core from its thread team (a team with a preempted thread stalls at every barrier)
                os.nice(19)
                torch.set_num_threads(1)
                payload, status = json.dumps({"result": fn()}), 0
            except BaseException as exc:  # reported to the parent, which raises it
                payload = json.dumps({"error": f"{type(exc).__name__}: {exc}"})
            finally:
                try:
                    with os.fdopen(write, "w") as f:
                        f.write(payload)
                finally:
                    os._exit(status)
        os.close(write)
        self._read: int | None = read

    def done(self) -> bool:
        """The child has sent its result (or died): :meth:`result` will not block."""
        return bool(select.select([self._read], [], [], 0)[0])

    def result(self) -> dict[str, Any]:
        """Wait for the child; its result, or PearError with its error."""
        with os.fdopen(self._read, "r") as f:
            data = f.read()
        self._read = None
        os.waitpid(self.pid, 0)
        msg = json.loads(data) if data else {"error": "the evaluation process died without a result"}
        if "error" in msg:
            raise PearError(f"evaluation process failed: {msg['error']}")
        return msg["result"]

    def cancel(self) -> None:
        """Kill and reap the child (the parent is stopping)."""
        if self._read is not None:
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
            os.close(self._read)
            self._read = None


def _die_with(parent: int) -> None:
    """Make this child get SIGKILL when its parent dies (a killed run leaves no evaluation running)."""
    import ctypes
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
