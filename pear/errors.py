"""Errors with exit codes, shared by the library and the CLI.

The CLI prints ``error: <message>`` on one line of stderr and exits with the error's code:

====  ==========================================================================
code  meaning
====  ==========================================================================
0     success
1     the job ran but its result is a failure (e.g. expert below its bar)
2     usage: unknown env/algo, bad option value, missing input file, an output
      that exists (without ``--overwrite``) or that is one of the inputs
3     bad data: corrupt, truncated or inconsistent file, wrong shapes, NaN/inf
4     the system refused: permission, read-only or full file system, a path of
      the wrong kind (a folder where a file is meant, or the reverse), or
      another pear process is writing that output
130   interrupted (Ctrl-C / SIGTERM); completed work is kept
====  ==========================================================================
"""

from __future__ import annotations

import errno
import os
import re


class PearError(Exception):
    """Base class: carries the process exit code the CLI uses."""

    exit_code = 1


class UsageError(PearError):
    """Bad arguments: unknown names, bad option values, missing input files."""

    exit_code = 2


class DataError(PearError):
    """A dataset or checkpoint that is corrupt, truncated, inconsistent or non-finite."""

    exit_code = 3


class SystemRefused(PearError):
    """The operating system refused: permission, read-only or full file system, a path of the wrong kind."""

    exit_code = 4


class Busy(SystemRefused):
    """Another pear process holds the lock of an output this command would write."""


class Interrupted(PearError):
    """The user interrupted a long job; finished work is on disk."""

    exit_code = 130


#: errno -> what the system said, in the words of an error line
_REASONS = {
    errno.EACCES: "permission denied", errno.EPERM: "operation not permitted", errno.EROFS: "read-only file system",
    errno.ENOSPC: "no space left on device", errno.EDQUOT: "disk quota exceeded", errno.EISDIR: "is a directory",
    errno.ENOTDIR: "not a directory (a file is in the way)", errno.ENOENT: "no such file or directory",
    errno.EEXIST: "exists already", errno.ENAMETOOLONG: "file name too long", errno.ENOTEMPTY: "folder not empty",
    errno.EXDEV: "on another file system", errno.EMFILE: "too many open files", errno.EIO: "input/output error",
    errno.EFBIG: "file too large", errno.ELOOP: "too many levels of symbolic links", errno.EBUSY: "busy",
}


def os_errno(exc: BaseException) -> int | None:
    """The errno of an OSError, also where h5py or PIL only wrote it into the message (``errno = 28``)."""
    if isinstance(exc, OSError) and exc.errno:
        return exc.errno
    match = re.search(r"errno = (\d+)", str(exc))
    return int(match.group(1)) if match else None


def os_error(exc: BaseException, path: str | os.PathLike | None = None) -> PearError:
    """An OSError (or a library's error that wraps one) as the PearError the CLI reports: a missing file is a
    usage error, everything else the system refused (exit code 4). The message names the path: ``path``
    where given, else the one the error carries."""
    code = os_errno(exc)
    where = path if path is not None else getattr(exc, "filename", None)
    if where is None:
        match = re.search(r"name = '([^']*)'", str(exc))
        where = match.group(1) if match else None
    other = getattr(exc, "filename2", None)
    reason = _REASONS.get(code) if code else None
    if reason is None:
        reason = (exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)) or type(exc).__name__
    target = f"{where}" + (f" -> {other}" if other else "") if where is not None else ""
    message = f"{target}: {reason}" if target else reason
    return (UsageError if code == errno.ENOENT else SystemRefused)(one_line(message))


def one_line(message: str) -> str:
    """A message on one line: every run of whitespace (library messages span lines) becomes one space."""
    return " ".join(str(message).split())
