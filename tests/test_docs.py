"""The front door and the guides name only what a fresh clone has: every project file they
quote exists, and every `python -m` command they give names a module that is there."""

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GUIDES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# a path inside the project, as the guides quote one (run outputs such as runs/wind-sweep
# have no suffix and are not matched; nor are placeholders such as aircraft/<name>/)
PROJECT_FILE = re.compile(
    r"\b(?:runs|examples|aircraft|analysis|bridge|controllers|tests|docs)/"
    r"[A-Za-z0-9_./-]+\.(?:toml|py|md|png|json|gif|csv|xml)\b"
)
MODULE = re.compile(r"python -m ([A-Za-z_][A-Za-z0-9_.]*)")


@pytest.mark.parametrize("guide", GUIDES, ids=lambda p: p.name)
def test_every_project_file_a_guide_quotes_exists(guide):
    quoted = sorted(set(PROJECT_FILE.findall(guide.read_text())))
    missing = [p for p in quoted if not (ROOT / p).exists()]
    assert not missing, f"{guide.name} quotes files a fresh clone lacks: {missing}"


@pytest.mark.parametrize("guide", GUIDES, ids=lambda p: p.name)
def test_every_module_a_guide_runs_is_there(guide):
    modules = sorted(set(MODULE.findall(guide.read_text())))
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    assert not missing, f"{guide.name} runs modules that are not there: {missing}"


def test_the_guides_are_found():
    assert len(GUIDES) > 5 and (ROOT / "README.md") in GUIDES  # a test over no files would assert nothing


HISTORY = re.compile(
    r"\bsessions? \d+|\bcalm(er)? hours?|\bslow(er)? hours?|\bthis (2-core )?VM\b|"
    r"before this (issue|change|session)|\bwork period|\bby hand in\b",
    re.I,
)


@pytest.mark.parametrize("guide", GUIDES, ids=lambda p: p.name)
def test_no_guide_tells_how_the_project_was_built_or_how_the_host_felt(guide):
    found = [ln for ln in guide.read_text().splitlines() if HISTORY.search(ln)]
    assert not found, f"{guide.name}: {found[:3]} (history goes in git log and CHANGELOG.md)"


@pytest.mark.flight
def test_the_papers_tables_are_what_the_code_gives_now():
    """docs/results.md and the tables docs/paper.md copies from it, against a fresh
    `python -m analysis.report` (`--check`): lockstep flights, so the same on any host."""
    from analysis import report

    assert report.check(ROOT / "docs") == []
