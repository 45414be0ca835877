"""The import rules of pyproject.toml's [tool.importlinter], checked with import-linter on the installed
layout: envs/ and experts/ install as pear.envs and pear.experts (package-dir), which import-linter cannot
see in the source tree, so the test copies the sources where the install puts them."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")


def staged(tmp: Path) -> Path:
    """The packages of pyproject.toml copied to their import paths under ``tmp`` (Python files only)."""
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    for package, folder in sorted(setup["package-dir"].items()):
        for src in (ROOT / folder).rglob("*.py"):
            dest = tmp / package.replace(".", "/") / src.relative_to(ROOT / folder)
            dest.parent.mkdir(parents=True, exist_ok=True)
            if not dest.exists():  # "pear" also holds pear/learn ...; pear.envs comes from envs/
                shutil.copy2(src, dest)
    shutil.copy2(ROOT / "pyproject.toml", tmp / "pyproject.toml")
    return tmp


def lint(tree: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT), "pyproject.toml", "--no-cache"], cwd=tree, capture_output=True,
                          text=True, env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"}, timeout=300)


pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed (pip install -e '.[test]')")


def test_layering_contracts_hold(tmp_path):
    result = lint(staged(tmp_path))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout and "6 kept" in result.stdout


def test_a_forbidden_import_breaks_its_contract(tmp_path):
    """An environment that imports the trainer fails the environments' contract, and the acyclic one (the
    learning core imports the envs): two broken."""
    tree = staged(tmp_path)
    base = tree / "pear" / "envs" / "base.py"
    base.write_text(base.read_text() + "\nimport pear.learn.trainer  # forbidden\n")
    result = lint(tree)
    assert result.returncode == 1
    assert "environments and experts import nothing of the learning code" in result.stdout
    assert "2 broken" in result.stdout and "pear.envs.base -> pear.learn.trainer" in result.stdout
    assert "- .envs -> .learn (1 import)" in result.stdout


def test_an_import_circle_breaks_the_acyclic_contract(tmp_path):
    """A lazy import back up the report's chain (the runs reading the page) is a circle, and fails."""
    tree = staged(tmp_path)
    runs = tree / "pear" / "workflows" / "report_runs.py"
    runs.write_text(runs.read_text() + "\n\ndef _page():\n    from pear.workflows.report_page import write_page\n"
                    "    return write_page\n")
    result = lint(tree)
    assert result.returncode == 1
    assert "no two modules (or packages) of one package import each other" in result.stdout
    assert "1 broken" in result.stdout
