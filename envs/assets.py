"""Where the MuJoCo assets shipped inside gymnasium-robotics live (read at run time, never copied)."""

from __future__ import annotations

import importlib.util
from functools import cache
from pathlib import Path

from pear.errors import UsageError


@cache
def robotics_assets() -> Path:
    """gymnasium-robotics' ``envs/assets`` folder, found without importing the package (slow, and it
    prints an unrelated notice at import)."""
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise UsageError("gymnasium-robotics is not installed: the Fetch and kitchen scenes load its assets")
    return Path(list(spec.submodule_search_locations)[0]) / "envs" / "assets"
