"""Sweep files: which flights a sweep is, checked before any of them flies. Pure code.

    scenario = "paper_triangle"        # a name in runs/scenarios/, or a path
    repeats = 3                        # seeds per point: seed, seed + 1, ...
    seed = 0                           # the master seed
    [grid]
    "wind.speed_m_s" = [0.0, 2.0, 4.0] # a dotted scenario field -> its values
    law = ["tracking", "integral"]
    [random]
    samples = 20
    "wind.from_deg" = { uniform = [0.0, 360.0] }   # also normal = [mu, sigma], choice = [...]

A point is one combination of the grid's values and one random sample (every random field
drawn once per sample); each point is flown `repeats` times, with flight seeds seed,
seed + 1, ... (the same seeds at every point, so points differ only in what is varied).
Each random field draws from its own stream, seeded by the master seed and the field's
name, so adding a field leaves the other fields' draws as they were. A field is a dotted
path into the resolved scenario (what a run folder's scenario.toml holds: `wind.speed_m_s`,
`links.leader.loss`, `law`, `vehicles`, `formation.eta_m`, ...); `law` replaces the law
and its parameters. Every point's scenario is built, and so checked, here.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sil import scenario as scenario_mod

KEYS = {"scenario", "repeats", "seed", "grid", "random"}
DISTRIBUTIONS = ("uniform", "normal", "choice")
# A sweep file's fields (type, default, meaning): docs/sweeps.md's reference is rendered from
# these (python -m analysis.docref) and a test holds them to from_dict.
FIELD_DOCS: dict[str, tuple[str, str, str]] = {
    "scenario": ("string", "required", "a scenario of runs/scenarios/ by name, or a path (relative to the sweep file)"),
    "repeats": ("integer >= 1", "1", "flights per point, with seeds seed, seed + 1, ..."),
    "seed": ("integer >= 0", "0", "the master seed: the first flight seed, and the random fields' streams"),
    "grid": (
        "table of field = [values]",
        "none",
        "every combination of the listed values of dotted scenario fields (`wind.speed_m_s`, `law`, ...); not `seed`",
    ),
    "random": (
        "table",
        "none",
        "`samples = N` draws of each field: `{ uniform = [low, high] }`, "
        "`{ normal = [mu, sigma] }` or `{ choice = [...] }`",
    ),
    "random.samples": ("integer >= 1", "required with [random]", "how many draws"),
}


class SweepError(ValueError):
    """A sweep file is invalid; the message names the field."""


@dataclass(frozen=True)
class Point:
    key: str  # stable id of (values, seed): a folder name and the resume key
    values: tuple[tuple[str, object], ...]  # the varied fields, in the sweep file's order
    seed: int


@dataclass
class Sweep:
    scenario_path: Path
    repeats: int = 1
    seed: int = 0
    grid: dict = field(default_factory=dict)  # field -> list of values
    random: dict = field(default_factory=dict)  # field -> {distribution: args}
    samples: int = 0
    text: str = ""  # the canonical form, for the fingerprint
    _base: dict = field(default_factory=dict, repr=False, compare=False)  # the resolved scenario, as a dict

    @property
    def fields(self) -> list[str]:
        return list(self.grid) + list(self.random)

    @property
    def fingerprint(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()[:16]

    def draws(self) -> dict[str, list]:
        """Each random field's samples, from its own stream."""
        out = {}
        for name, dist in self.random.items():
            rng = np.random.default_rng([self.seed, zlib.crc32(name.encode())])
            ((kind, args),) = dist.items()
            if kind == "uniform":
                vals = rng.uniform(args[0], args[1], self.samples)
            elif kind == "normal":
                vals = rng.normal(args[0], args[1], self.samples)
            else:
                vals = [args[i] for i in rng.integers(0, len(args), self.samples)]  # type: ignore[assignment]  # a list of choices, not an array
            out[name] = [v.item() if hasattr(v, "item") else v for v in vals]
        return out

    def points(self) -> list[Point]:
        draws = self.draws()
        grid = [[(name, v) for v in values] for name, values in self.grid.items()]
        combos = list(itertools.product(*grid)) if grid else [()]
        samples = range(self.samples) if self.random else [None]
        out = []
        for combo in combos:
            for s in samples:
                values = tuple(combo) + (tuple((n, draws[n][s]) for n in self.random) if s is not None else ())
                for r in range(self.repeats):
                    seed = self.seed + r
                    key = hashlib.sha256(json.dumps([list(values), seed]).encode()).hexdigest()[:12]
                    out.append(Point(key, values, seed))
        return out

    def scenario_dict(self, point: Point) -> dict:
        """The resolved scenario of a point, as a dict (checked by scenario.from_dict)."""
        d = copy.deepcopy(self._base)
        for name, value in point.values:
            apply(d, name, value)
        d["seed"] = point.seed
        return d

    def check(self) -> list[Point]:
        """Every point's scenario built (so checked); the points. SweepError names the first bad one."""
        pts = self.points()
        seen = set()
        for p in pts:
            if p.values in seen:
                continue  # the repeats of a point differ only in the seed
            seen.add(p.values)
            try:
                scenario_mod.from_dict(self.scenario_dict(p), "sweep")
            except scenario_mod.ScenarioError as exc:
                where = ", ".join(f"{n} = {v!r}" for n, v in p.values) or "the scenario itself"
                raise SweepError(
                    f"the point {where} is not a scenario the SIL flies: {str(exc).removeprefix('sweep: ')}"
                ) from None
        return pts


def apply(d: dict, name: str, value) -> None:
    """Set a dotted field of a resolved scenario dict; SweepError if there is no such field."""
    scenario_mod.set_field(d, name, value, where="[grid]/[random] ", error=SweepError)


def load(path: str | Path) -> Sweep:
    path = Path(path)
    try:
        d = scenario_mod.read_toml(path, what="sweep file")
    except scenario_mod.ScenarioError as exc:
        raise SweepError(str(exc)) from None
    return from_dict(d, str(path), path.parent)


def from_dict(d: dict, source: str = "sweep", here: Path = Path(".")) -> Sweep:
    unknown = sorted(set(d) - KEYS)
    if unknown:
        raise SweepError(f"{source}: unknown key {unknown[0]!r} (accepted: {', '.join(sorted(KEYS))})")
    if "scenario" not in d or not isinstance(d["scenario"], str):
        raise SweepError(f"{source}: scenario must name a scenario of runs/scenarios/ or a path")
    scen = _scenario_path(d["scenario"], here)
    if scen is None:
        raise SweepError(
            f"{source}: scenario {d['scenario']!r} is neither a file nor one of {', '.join(scenario_mod.shipped())}"
        )
    sw = Sweep(scen)
    for key in ("repeats", "seed"):
        if key in d:
            v = d[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if key == "repeats" else 0):
                raise SweepError(f"{source}: {key} must be a whole number >= {1 if key == 'repeats' else 0}, got {v!r}")
            setattr(sw, key, v)
    grid = d.get("grid", {})
    if not isinstance(grid, dict):
        raise SweepError(f"{source}: [grid] must be a table of field = [values]")
    for name, values in grid.items():
        if name == "seed":
            raise SweepError(f"{source}: [grid] seed: flight seeds come from `seed` and `repeats`")
        if not isinstance(values, list) or not values:
            raise SweepError(f"{source}: [grid] {name!r} must be a non-empty list of values, got {values!r}")
        sw.grid[name] = values
    rnd = dict(d.get("random", {}))
    if not isinstance(d.get("random", {}), dict):
        raise SweepError(f"{source}: [random] must be a table")
    if rnd:
        samples = rnd.pop("samples", None)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise SweepError(f"{source}: [random] needs samples = N (a whole number >= 1), got {samples!r}")
        sw.samples = samples
        for name, dist in rnd.items():
            if name in sw.grid:
                raise SweepError(f"{source}: {name!r} is both in [grid] and in [random]")
            if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
                raise SweepError(
                    f"{source}: [random] {name!r} must be one of {{ uniform = [low, high] }}, "
                    f"{{ normal = [mu, sigma] }}, {{ choice = [...] }}; got {dist!r}"
                )
            ((kind, args),) = dist.items()
            if not isinstance(args, list) or not args:
                raise SweepError(f"{source}: [random] {name!r} {kind} needs a list, got {args!r}")
            if kind in ("uniform", "normal"):
                if len(args) != 2 or not all(
                    isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a) for a in args
                ):
                    raise SweepError(f"{source}: [random] {name!r} {kind} = [two finite numbers], got {args!r}")
                if kind == "uniform" and not args[0] < args[1]:
                    raise SweepError(f"{source}: [random] {name!r} uniform = [low, high] with low < high, got {args!r}")
                if kind == "normal" and not args[1] > 0:
                    raise SweepError(f"{source}: [random] {name!r} normal = [mu, sigma] with sigma > 0, got {args!r}")
            sw.random[name] = {kind: args}
    try:
        sw._base = scenario_mod.load(scen).to_dict()
    except scenario_mod.ScenarioError as exc:
        raise SweepError(f"{source}: scenario: {exc}") from None
    for name in sw.fields:
        apply(copy.deepcopy(sw._base), name, 0)  # the field exists (its values are checked per point)
    sw.text = json.dumps(
        {
            "scenario": str(scen.resolve()),
            "scenario_text": scen.read_text(),
            "repeats": sw.repeats,
            "seed": sw.seed,
            "grid": sw.grid,
            "random": sw.random,
            "samples": sw.samples,
        },
        sort_keys=True,
    )
    return sw


def _scenario_path(name: str, here: Path) -> Path | None:
    """A path, one relative to the sweep file, or a shipped scenario's name (scenario.find)."""
    if (here / name).is_file() and not Path(name).is_file():
        return here / name
    try:
        return scenario_mod.find(name)
    except scenario_mod.ScenarioError:
        return None
