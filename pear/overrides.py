"""``KEY=VALUE`` overrides as `--set` takes them, shared by the CLI and the suites a sweep reads."""

from __future__ import annotations

import json
from typing import Any

from pear.errors import UsageError


def parse_sets(items: list[str] | None) -> dict[str, Any]:
    """``["a=1", "b=x"]`` -> ``{"a": 1, "b": "x"}``; values are JSON when they parse as JSON."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--set expects key=value, got {item!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out
