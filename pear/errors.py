"""Errors with exit codes, shared by the library and the CLI.

The CLI prints ``error: <message>`` on one line of stderr and exits with the error's code:

====  ==========================================================================
code  meaning
====  ==========================================================================
0     success
1     the job ran but its result is a failure (e.g. expert below its bar)
2     usage: unknown env/algo, bad option value, missing input file
3     bad data: corrupt, truncated or inconsistent file, wrong shapes, NaN/inf
130   interrupted (Ctrl-C / SIGTERM); completed work is kept
====  ==========================================================================
"""

from __future__ import annotations


class PearError(Exception):
    """Base class: carries the process exit code the CLI uses."""

    exit_code = 1


class UsageError(PearError):
    """Bad arguments: unknown names, bad option values, missing input files."""

    exit_code = 2


class DataError(PearError):
    """A dataset or checkpoint that is corrupt, truncated, inconsistent or non-finite."""

    exit_code = 3


class Interrupted(PearError):
    """The user interrupted a long job; finished work is on disk."""

    exit_code = 130
