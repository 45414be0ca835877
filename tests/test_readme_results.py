"""The numbers the READMEs show are the run folders': each table or list they embed (between
``<!-- NAME: FILE -->`` and ``<!-- /NAME -->``, written by scripts/reports.sh) is its report's file as it
stands, and the findings and tables both READMEs open with are what the report code computes now from the run
folders that report lists in its summary.json."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
READMES = [ROOT / "README.md", ROOT / "results" / "README.md"]
BLOCK = re.compile(r"<!-- ([\w-]+): (\S+) -->\n(.*?)<!-- /\1 -->", re.S)
#: the files the READMEs open with, and how the report code makes each from the summary rows
OPENING = ("findings.md", "table_headline.md", "table_cuts.md")


def blocks(readme: Path) -> list[tuple[str, Path, str]]:
    return [(name, ROOT / file, text) for name, file, text in BLOCK.findall(readme.read_text())]


@pytest.mark.parametrize("readme", READMES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_embedded_block_is_its_reports_file(readme):
    found = blocks(readme)
    assert found, f"{readme} embeds nothing"
    for name, file, text in found:
        assert file.is_file(), f"{readme}: block {name} embeds {file}, which does not exist"
        assert text == file.read_text(), f"{readme}: block {name} is not {file} (run bash scripts/reports.sh)"


@pytest.mark.parametrize("readme", READMES, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_readme_opens_with_the_findings_and_the_compact_table(readme):
    """The first embedded blocks are the findings (five sentences at most) and the headline table (eight columns
    at most), before any other section's table."""
    found = blocks(readme)
    first = [file.name for _, file, _ in found[:2]]
    assert first == ["findings.md", "table_headline.md"], first
    findings = found[0][2].strip().splitlines()
    assert 1 <= len(findings) <= 5 and all(line.startswith("- ") for line in findings)
    header = next(line for line in found[1][2].splitlines() if line.startswith("| env |"))
    assert header.count("|") - 1 <= 8


@pytest.fixture(scope="module")
def recomputed() -> dict[Path, str]:
    """The opening files of every report the READMEs open with, computed again from its run folders."""
    from pear.workflows import report_stats
    from pear.workflows.report_runs import find_runs

    out = {}
    folders = {file.parent for readme in READMES for _, file, _ in blocks(readme) if file.name in OPENING}
    for folder in folders:
        listed = [(folder / p).resolve() for p in json.loads((folder / "summary.json").read_text())["runs"]]
        gone = [str(p) for p in listed if not p.is_dir()]
        assert not gone, f"{folder} lists run folders that are gone (run bash scripts/reports.sh): {gone[:3]}"
        rows = report_stats.summary(find_runs(listed))
        made = {"findings.md": report_stats.findings, "table_headline.md": report_stats.table_headline,
                "table_cuts.md": report_stats.table_cuts}
        out.update({folder / name: make(rows) for name, make in made.items()})
    return out


def test_the_opening_numbers_are_the_run_folders(recomputed):
    assert recomputed
    for readme in READMES:
        for name, file, text in blocks(readme):
            if file.name in OPENING:
                assert text == recomputed[file], f"{readme}: {name} differs from its run folders' numbers"
