"""formation_sil: fly a formation from Python and get its run back.

    import formation_sil as fs

    sc = fs.Scenario.load("paper_triangle")                  # a shipped name or a path
    sc = sc.replace({"vehicles": 4, "wind.speed_m_s": 2.0})  # dotted fields, as a sweep's
    run = fs.fly(sc)                                         # lockstep through the SIL
    run.metrics["steady_error_m"]                            # metrics.json, as a dict
    run.trajectory["x_east_m"]                               # trajectory.csv, numpy arrays by column
    fs.Run.open(run.folder)                                  # a finished run folder, again

Every scenario is validated as the command line validates it: a bad field is a
ScenarioError (a ValueError) naming it. `fly` takes the launcher's options as keywords
(`fs.OPTIONS` lists them); they change how the flight is flown, never what is flown,
which is the scenario's. Units SI, frames ENU, as in the run folder (docs/reference.md).
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from bridge import trajectory as trajectory_mod
from controllers.scenario import Scenario as TypedScenario
from controllers.scenario import ScenarioError
from sil import launch, runfolder
from sil import plots as plots_mod
from sil import scenario as scenario_mod
from sil.options import FIELD_DOCS, FlightOptions

__all__ = ["Scenario", "Run", "fly", "ScenarioError", "OPTIONS", "shipped"]

# How fly() flies unless told otherwise: the command line's defaults, but quiet and without figures.
DEFAULTS = replace(FlightOptions(), warm_start=True, pack=None, plots=False, quiet=True)
# The options fly() takes (FlightOptions' fields but realtime), each with what it does and its default here.
OPTIONS: dict[str, str] = {
    name: f"{doc} (default {getattr(DEFAULTS, name)!r})" for name, doc in FIELD_DOCS.items() if name != "realtime"
}


def shipped() -> list[str]:
    """The names of the scenarios that come with the project."""
    return scenario_mod.shipped()


class Scenario:
    """A validated scenario: what to fly. Read its fields as attributes (`sc.vehicles`,
    `sc.duration_s`, `sc.formation.shape`); change them with `replace`, which gives a new,
    validated scenario."""

    __slots__ = ("typed",)

    def __init__(self, typed: TypedScenario):
        if not isinstance(typed, TypedScenario):
            raise TypeError(
                f"Scenario wraps a controllers.scenario.Scenario; use Scenario.load or "
                f"Scenario.from_dict, not {type(typed).__name__}"
            )
        self.typed = typed

    @classmethod
    def load(cls, name_or_path: str | Path = "paper_triangle") -> Scenario:
        """A scenario file by path, or a shipped scenario by name (`shipped()`)."""
        return cls(scenario_mod.load(name_or_path))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], source: str = "scenario") -> Scenario:
        """A scenario from tables of the TOML's shape (`{"vehicles": 4, "formation":
        {"shape": "line"}}`); what is not given takes its default."""
        if not isinstance(d, Mapping):
            raise ScenarioError(f"{source} must be a dict of the scenario file's tables, got {type(d).__name__}")
        return cls(scenario_mod.from_dict(copy.deepcopy(dict(d)), source))

    def replace(self, changes: Mapping[str, Any]) -> Scenario:
        """A new scenario with dotted fields set, as a sweep's (`{"wind.speed_m_s": 2.0,
        "vehicles": 4, "law": "integral"}`), validated; ScenarioError names a field the
        scenario does not have or a value it refuses."""
        d = self.typed.to_dict()
        for name, value in dict(changes).items():
            scenario_mod.set_field(d, name, value, where="replace: ")
        return Scenario.from_dict(d, "replace")

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario (every default written out), as a run folder's scenario.toml holds it."""
        return self.typed.to_dict()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.typed, name)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and other.typed == self.typed

    def __hash__(self) -> int:
        return hash(self.typed)

    def __repr__(self) -> str:
        sc = self.typed
        return (
            f"Scenario({sc.name!r}: {sc.vehicles} vehicles, {sc.duration_s:g} s, law {sc.law!r}, "
            f"shape {sc.formation.shape!r}, topology {sc.topology!r})"
        )


@dataclass(frozen=True)
class Run:
    """A flown run folder. `metrics` is its metrics.json; `trajectory` its trajectory.csv as
    numpy arrays by column name (read when first asked); `events` what happened in flight;
    `checks` the scenario's [expect] thresholds as (name, value, ok); `error` why the flight
    stopped early (None when it flew its whole duration)."""

    folder: Path
    metrics: dict[str, Any]
    checks: tuple[Any, ...] = ()
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def open(cls, folder: str | Path) -> Run:
        """A finished run folder (one `fly` or `python -m bridge.launch` wrote)."""
        folder = Path(folder)
        path = folder / "metrics.json"
        if not path.is_file():
            raise FileNotFoundError(f"{folder} is not a run folder: it has no metrics.json")
        m = json.loads(path.read_text())
        checks: tuple[Any, ...] = ()
        if (folder / "scenario.toml").is_file():
            checks = tuple(runfolder.check(m, scenario_mod.load(folder / "scenario.toml").expect))
        return cls(folder, m, checks)

    @property
    def trajectory(self) -> dict[str, np.ndarray]:
        if "trajectory" not in self._cache:
            path = self.folder / "trajectory.csv"
            if not path.is_file():
                raise FileNotFoundError(f"{self.folder} has no trajectory.csv (flown with trajectory=False?)")
            self._cache["trajectory"] = trajectory_mod.read(path)
        got: dict[str, np.ndarray] = self._cache["trajectory"]
        return got

    @property
    def events(self) -> list[dict[str, Any]]:
        return list(self.metrics.get("events", []))

    @property
    def scenario(self) -> Scenario:
        """The scenario as flown (the run folder's resolved scenario.toml)."""
        return Scenario.load(self.folder / "scenario.toml")

    @property
    def error(self) -> str | None:
        return self.metrics.get("error")

    @property
    def passed(self) -> bool:
        """Flown to the end, and every [expect] threshold met."""
        return self.error is None and all(ok for _, _, ok in self.checks)

    def vehicle(self, i: int) -> dict[str, np.ndarray]:
        """Vehicle i's rows of the trajectory."""
        t = self.trajectory
        rows = t["vehicle"] == i
        if not rows.any():
            raise KeyError(f"vehicle {i} is not in this run (1..{int(t['vehicle'].max())})")
        return {k: v[rows] for k, v in t.items()}

    def plot(self) -> list[Path]:
        """Draw the run folder's figures (as `python -m analysis.plots RUN_DIR`); their paths."""
        return plots_mod.redraw(self.folder)


def fly(
    scenario: Scenario | str | Path | Mapping[str, Any] = "paper_triangle",
    realtime: bool = False,
    out: str | Path | None = None,
    **options: Any,
) -> Run:
    """Fly a scenario through the SIL (JSBSim sim nodes and controller nodes, over UDP and
    MAVLink) and return its run. realtime False: lockstep, as fast as the host allows and
    the same bytes for the same seed; True: paced to the wall clock, with a ground-station
    port. out: the run folder (default runs/<name>-<UTC time>/ of the working directory).
    options: the launcher's (OPTIONS). A flight that fails (a law raised, a node stalled)
    still returns its run, with `error` saying why."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise TypeError(
            f"fly() has no option {unknown[0]!r}; the options are {', '.join(OPTIONS)} (a change "
            "of what is flown is Scenario.replace's)"
        )
    if isinstance(scenario, Scenario):
        typed = scenario.typed
    elif isinstance(scenario, Mapping):
        typed = Scenario.from_dict(scenario).typed
    else:
        typed = scenario_mod.load(scenario)
    opts = replace(DEFAULTS, **options, realtime=realtime)
    res = launch.run(scenario=typed, out=out, options=opts)
    return Run(res.out, res.metrics, tuple(res.checks))
