"""Scenario files: a scenario by path or shipped name, read, validated and typed.

The typed scenario and its validation are the pure core's (controllers/scenario.py); this
module adds the files: the shipped scenarios (runs/scenarios/NAME.toml, package data) and
TOML reading. Everything of controllers.scenario is here too, so one import serves.
"""

from __future__ import annotations

from pathlib import Path

from bridge import shipped as shipped_files
from bridge import tomlfile
from controllers.scenario import *  # noqa: F403  (this module is the scenario's one import for the application)
from controllers.scenario import Scenario, ScenarioError, from_dict

SCENARIO_DIR, DEFAULT_SCENARIO = shipped_files.SCENARIO_DIR, shipped_files.DEFAULT_SCENARIO


def read_toml(path: str | Path, what: str = "scenario file") -> dict:
    """A TOML file as a dict; a missing or malformed file is a ScenarioError naming it."""
    return tomlfile.read(path, what, ScenarioError)


def shipped() -> list[str]:
    """The names of the scenarios that come with the project (runs/scenarios/NAME.toml)."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def find(name_or_path: str | Path) -> Path:
    """A scenario file: a path, or the name of a shipped scenario (`diamond_circle`); a
    ScenarioError naming both when it is neither."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    if len(p.parts) == 1:
        named = SCENARIO_DIR / (p.name if p.suffix == ".toml" else f"{p.name}.toml")
        if named.is_file():
            return named
    raise ScenarioError(f"scenario file {p} does not exist, nor is it a shipped scenario ({', '.join(shipped())})")


def load(path: str | Path = DEFAULT_SCENARIO) -> Scenario:
    """A scenario by path or shipped name, validated."""
    found = find(path)
    return from_dict(read_toml(found), source=str(found))
