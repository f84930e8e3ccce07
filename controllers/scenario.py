"""The typed scenario: what to fly, as plain frozen data, and its validation (pure code).

`from_dict(d)` takes a scenario's tables (the TOML's shape, parsed) and returns a
`Scenario`, or raises ScenarioError naming the first bad field and what it accepts;
unknown keys are rejected. `Scenario.to_dict()` is the resolved scenario (every default
written out), what a run folder's scenario.toml holds. Files are read elsewhere
(sil/scenario.py for scenario files and shipped names; a node reads its run folder's
scenario.toml with bridge.tomlfile).
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Iterable

from aircraft import model as aircraft_model
from bridge import checks, frames
from bridge.faults import LinkFaultSpec
from controllers import estimators, paths, registry, scenario_commands, shapes
from controllers.formation import Formation, FormationSpec
from controllers.guidance import Settings as GuidanceSettings
from controllers.law import Airframe, Limits
from controllers.sensors import (
    DEFAULT_PROFILE,
    PROFILES,
    SensorFault,
    SensorsConfig,
    SensorSpec,
    SensorSpecError,
)
from controllers.sensors import KINDS as SENSOR_KINDS

__all__ = [
    "ScenarioError",
    "Wind",
    "Expect",
    "Event",
    "Scenario",
    "from_dict",
    "with_overrides",
    "set_field",
    "motor_failure_option",
    "motor_failure_options",
    "FORMATION_KEYS",
]


class ScenarioError(ValueError):
    """A scenario file or option is invalid; the message names the field."""


def _number(where: str, value: object, *, minimum: float | None = None, positive: bool = False) -> float:
    return checks.number(where, value, minimum=minimum, positive=positive, error=ScenarioError)


def _integer(where: str, value: object, *, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ScenarioError(f"{where} must be a whole number >= {minimum}, got {value!r}")
    return value


@dataclass(frozen=True)
class Wind:
    speed_m_s: float = 0.0
    from_deg: float = 0.0  # direction it blows from, clockwise from north
    turbulence: str = "none"  # none | light | moderate | severe

    def velocity_enu(self) -> tuple[float, float, float]:
        """Air velocity (where the air goes), m/s, ENU."""
        to = math.radians(self.from_deg) + math.pi
        return (self.speed_m_s * math.sin(to), self.speed_m_s * math.cos(to), 0.0)


@dataclass(frozen=True)
class Expect:
    steady_error_max_m: float | None = None
    settle_time_max_s: float | None = None
    link_loss_max: int | None = None
    max_tilt_deg: float | None = None
    min_separation_m: float | None = None  # the closest two vehicles may come, m
    crashes_max: int = 0  # crashes (controllers/crash.py) a flight may have
    estimation_error_rms_max_m: float | None = None  # `estimation_error_rms_m` must stay below, m
    estimation_error_max_max_m: float | None = None  # `estimation_error_max_m` must stay below, m
    nees_max: float | None = None  # the flight's mean NEES must stay below


@dataclass(frozen=True)
class Event:
    """A timed change ([[events]]): at at_s (s) the leader's path, its speed (m/s) or the
    formation's shape changes, each over transition_s (s); or a command, a mission or
    parameters go to some vehicles (controllers/scenario_commands.py)."""

    at_s: float
    transition_s: float = 2.0
    path: tuple[tuple[str, object], ...] | None = None  # a [leader]-like table
    speed_m_s: float | None = None
    formation: tuple[tuple[str, object], ...] | None = None  # shape, eta_m, gamma_m, slots_m
    command: tuple[tuple[str, object], ...] | None = None  # ("name", ...) and the command's keys
    mission: tuple[tuple[float, float, float], ...] | None = None  # waypoints, m ENU
    param: tuple[tuple[str, float], ...] | None = None
    vehicle: tuple[int, ...] | None = None  # whom command, mission and param are for
    motor_failure: tuple[int, int] | None = None  # (vehicle, rotor): that rotor gives no thrust from at_s
    gnss_outage_s: float | None = None  # s: the GNSS has no fix for this long from at_s
    imu_bias_step: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None  # (m/s^2, rad/s) FLU
    gnss_jump_m: tuple[float, float, float] | None = None  # m ENU: added to the GNSS error

    def kinds(self) -> list[str]:
        return [k for k in EVENT_KINDS if getattr(self, k) is not None]

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"at_s": self.at_s, "transition_s": self.transition_s}
        for k in ("path", "formation", "param"):
            if getattr(self, k) is not None:
                d[k] = {key: _listed(v) for key, v in getattr(self, k)}
        if self.speed_m_s is not None:
            d["speed_m_s"] = self.speed_m_s
        if self.command is not None:
            c = dict(self.command)
            d["command"] = c.pop("name")
            d.update({k: _listed(v) for k, v in c.items()})
        if self.mission is not None:
            d["mission"] = _listed(self.mission)
        if self.vehicle is not None:
            d["vehicle"] = list(self.vehicle)
        if self.motor_failure is not None:
            d["motor_failure"] = {"vehicle": self.motor_failure[0], "rotor": self.motor_failure[1]}
        if self.gnss_outage_s is not None:
            d["gnss_outage_s"] = self.gnss_outage_s
        if self.imu_bias_step is not None:
            d["imu_bias_step"] = {"accel_m_s2": list(self.imu_bias_step[0]), "gyro_rad_s": list(self.imu_bias_step[1])}
        if self.gnss_jump_m is not None:
            d["gnss_jump_m"] = list(self.gnss_jump_m)
        return d


EVENT_KINDS = (
    "path",
    "speed_m_s",
    "formation",
    "command",
    "mission",
    "param",
    "motor_failure",
    "gnss_outage_s",
    "imu_bias_step",
    "gnss_jump_m",
)
SENSOR_FAULTS = ("gnss_outage_s", "imu_bias_step", "gnss_jump_m")


def _listed(v: Any) -> Any:
    """Tuples (as a frozen scenario holds them) back to TOML lists."""
    return [_listed(x) for x in v] if isinstance(v, tuple) else v


def _tupled(v: Any) -> Any:
    return tuple(_tupled(x) for x in v) if isinstance(v, list) else v


@dataclass(frozen=True)
class Scenario:
    name: str = "paper_triangle"
    description: str = ""
    vehicles: int = 3
    duration_s: float = 20.0
    law: str = registry.DEFAULT_LAW  # a registry name or module:Class (controllers/registry.py)
    law_params: tuple[tuple[str, object], ...] = ()  # the [law] table's own keys, sorted
    vehicle: str | tuple[str, ...] = aircraft_model.DEFAULT_VEHICLE  # airframe of the fleet, or of each vehicle
    seed: int = 0
    control_rate_hz: float = 90.0
    fdm_rate_hz: float = 360.0
    settle_band_m: float = 0.05
    steady_window_s: float = 5.0
    origin_lat_deg: float = -23.2102  # ITA, Sao Jose dos Campos, where the paper was written
    origin_lon_deg: float = -45.8757
    leader: tuple[tuple[str, object], ...] = (
        ("path", "line"),
        ("speed_m_s", 0.5),
        ("heading_deg", 90.0),
        ("altitude_m", 2.0),
    )  # the [leader] table: its path
    formation: FormationSpec = field(default_factory=FormationSpec)
    initial_positions_m: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 2.0), (-2.0, 0.0, 2.0), (-4.0, 0.0, 2.0))
    initial_spacing_m: float = 2.0
    wind: Wind = field(default_factory=Wind)
    expect: Expect = field(default_factory=Expect)
    leader_link: LinkFaultSpec = field(default_factory=LinkFaultSpec)  # leader -> follower MAVLink links
    sim_link: LinkFaultSpec = field(default_factory=LinkFaultSpec)  # controller <-> sim X-Plane links
    leader_timeout_s: float = 0.5  # follower failsafe: leader data older than this is lost; 0 disables
    links_cut: tuple[tuple[int, int, float, float], ...] = ()  # (from, to, start s, end s): that link carries nothing
    events: tuple["Event", ...] = ()  # timed changes, in time order
    topology: str = "star"  # who hears whom: star | chain | mesh | follows
    follows: tuple[int, ...] = ()  # topology "follows": the vehicle each of vehicles 2..N follows
    guidance: GuidanceSettings = field(default_factory=GuidanceSettings)  # commanded flight ([guidance])
    sensors: SensorsConfig = field(default_factory=SensorsConfig)  # what each vehicle carries ([sensors])
    estimator: str = estimators.TRUTH  # resolved: "truth" without sensors, else a name or module:Class
    estimator_params: tuple[tuple[str, object], ...] = ()  # the [estimator] table's own keys

    @functools.cached_property
    def formation_model(self) -> Formation:
        """The leader's path and the fleet's slots (controllers/formation.py)."""
        return _formation(self, "scenario")

    def tangent_frame(self) -> frames.LocalTangentFrame:
        """The ENU frame at the scenario's origin on the simulated planet (lat/lon <-> m)."""
        radius = aircraft_model.load(self.airframe(1)).world.radius_m
        return frames.LocalTangentFrame(math.radians(self.origin_lat_deg), math.radians(self.origin_lon_deg), radius)

    def commands_for(self, vehicle: int) -> list[tuple[float, object]]:
        """(at_s, command) of the [[events]] for vehicle i, for its per-vehicle step."""
        if not any(ev.command or ev.mission or ev.param for ev in self.events):
            return []
        return scenario_commands.commands_for(self, vehicle, self.tangent_frame())

    def motor_failures_for(self, vehicle: int) -> tuple[tuple[float, int], ...]:
        """(at_s, rotor) of the motor failures of vehicle i, in time order (the sim node's faults)."""
        return tuple(
            (ev.at_s, ev.motor_failure[1])
            for ev in self.events
            if ev.motor_failure is not None and ev.motor_failure[0] == vehicle
        )

    def followed(self, vehicle: int) -> int | None:
        """The vehicle whose position vehicle i's reference is built on (None for the leader)."""
        if vehicle == 1:
            return None
        if self.topology == "chain":
            return vehicle - 1
        if self.topology == "follows":
            return self.follows[vehicle - 2]
        return 1

    def hears(self, vehicle: int) -> tuple[int, ...]:
        """The vehicles whose LOCAL_POSITION_NED vehicle i receives: the one it follows, and
        in a mesh every other vehicle."""
        if self.topology == "mesh":
            return tuple(j for j in range(1, self.vehicles + 1) if j != vehicle)
        f = self.followed(vehicle)
        return () if f is None else (f,)

    def link_faults(self, sender: int, receiver: int) -> LinkFaultSpec:
        """The faults on the vehicle link from sender to receiver: [links.leader]'s, with
        the windows of [links] cut for that link added to its outages."""
        cut = tuple((t0, t1) for a, b, t0, t1 in self.links_cut if (a, b) == (sender, receiver))
        if not cut:
            return self.leader_link
        return replace(self.leader_link, outages_s=self.leader_link.outages_s + cut)

    def link_cut(self, sender: int, receiver: int, t: float) -> bool:
        """True when [links] cut stops the link from sender to receiver at time t (s)."""
        return any((a, b) == (sender, receiver) and t0 <= t < t1 for a, b, t0, t1 in self.links_cut)

    def heard_by(self, vehicle: int) -> tuple[int, ...]:
        """The vehicles that receive vehicle i's samples."""
        return tuple(j for j in range(1, self.vehicles + 1) if vehicle in self.hears(j))

    @property
    def law_params_dict(self) -> dict[str, Any]:
        return dict(self.law_params)

    @property
    def estimator_params_dict(self) -> dict[str, Any]:
        return dict(self.estimator_params)

    def sensors_for(self, vehicle: int) -> SensorSpec:
        """The sensors vehicle i carries: [sensors]' profile and overrides, a list's i-th entry."""
        return self.sensors.spec(vehicle)

    @property
    def sensing(self) -> bool:
        """True when some vehicle flies on its sensors (a profile other than truth)."""
        return any(self.sensors_for(i).active for i in range(1, self.vehicles + 1))

    def sensor_faults_for(self, vehicle: int) -> tuple[SensorFault, ...]:
        """The [[events]]' sensor faults of vehicle i (every vehicle's when the event names none)."""
        out = []
        for ev in self.events:
            if ev.vehicle is not None and vehicle not in ev.vehicle:
                continue
            if ev.gnss_outage_s is not None:
                out.append(SensorFault(ev.at_s, "gnss_outage", ev.gnss_outage_s))
            if ev.imu_bias_step is not None:
                out.append(SensorFault(ev.at_s, "imu_bias_step", ev.imu_bias_step))
            if ev.gnss_jump_m is not None:
                out.append(SensorFault(ev.at_s, "gnss_jump", ev.gnss_jump_m))
        return tuple(out)

    def airframe(self, vehicle: int) -> str:
        """The airframe (a folder of aircraft/) that vehicle i (1-based) flies."""
        return self.vehicle if isinstance(self.vehicle, str) else self.vehicle[vehicle - 1]

    @property
    def airframes(self) -> tuple[str, ...]:
        """The fleet's airframes, vehicle by vehicle."""
        return tuple(self.airframe(i) for i in range(1, self.vehicles + 1))

    def initial_position(self, vehicle: int) -> tuple[float, float, float]:
        """Start of vehicle i (1-based), ENU m: listed, or the line continued behind."""
        listed = self.initial_positions_m
        if vehicle <= len(listed):
            return listed[vehicle - 1]
        last = listed[-1]
        return (last[0] - self.initial_spacing_m * (vehicle - len(listed)), last[1], last[2])

    @property
    def periods(self) -> int:
        """Number of control periods in the flight."""
        return int(round(self.duration_s * self.control_rate_hz))

    @property
    def substeps(self) -> int:
        return int(round(self.fdm_rate_hz / self.control_rate_hz))

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario, as TOML-ready nested tables (None values dropped)."""
        d = asdict(self)
        d["law"] = {"name": self.law, **dict(self.law_params)}
        del d["law_params"]
        d["vehicle"] = self.vehicle if isinstance(self.vehicle, str) else list(self.vehicle)
        d["leader"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.leader}
        if "waypoints_m" in d["leader"]:
            d["leader"]["waypoints_m"] = [list(p) for p in d["leader"]["waypoints_m"]]
        d["formation"] = self.formation.table()
        d["initial"] = {"positions_m": [list(p) for p in self.initial_positions_m], "spacing_m": self.initial_spacing_m}
        del d["initial_positions_m"], d["initial_spacing_m"]
        d["world"] = {"origin_lat_deg": d.pop("origin_lat_deg"), "origin_lon_deg": d.pop("origin_lon_deg")}
        d["expect"] = {k: v for k, v in d["expect"].items() if v is not None}

        def link(spec: LinkFaultSpec) -> dict[str, Any]:
            out = asdict(spec)
            out["outages_s"] = [list(w) for w in spec.outages_s]
            return out

        sim = {k: v for k, v in link(self.sim_link).items() if k in ("loss", "duplicate")}
        d["links"] = {"leader_timeout_s": d.pop("leader_timeout_s"), "leader": link(self.leader_link), "sim": sim}
        cut = d.pop("links_cut")
        if cut:
            d["links"]["cut"] = [[a, b] if (t0, t1) == (0.0, math.inf) else [a, b, t0, t1] for a, b, t0, t1 in cut]
        d["topology"] = {"kind": d.pop("topology")}
        follows = d.pop("follows")
        if follows:
            d["topology"]["follows"] = list(follows)
        d["events"] = [e.to_dict() for e in self.events]
        if not d["events"]:
            del d["events"]
        if self.guidance == GuidanceSettings():
            del d["guidance"]
        del d["leader_link"], d["sim_link"]
        d["sensors"] = self.sensors.table()
        if d["sensors"] == {"profile": DEFAULT_PROFILE}:
            del d["sensors"]
        d["estimator"] = {"name": self.estimator, **dict(self.estimator_params)}
        del d["estimator_params"]
        if not self.estimator_params and self.estimator == (
            estimators.DEFAULT_ESTIMATOR if self.sensing else estimators.TRUTH
        ):
            del d["estimator"]  # the default: it resolves again when the sensors change
        return d


_TOP = {
    "name",
    "description",
    "vehicles",
    "duration_s",
    "law",
    "vehicle",
    "seed",
    "control_rate_hz",
    "fdm_rate_hz",
    "settle_band_m",
    "steady_window_s",
    "leader",
    "formation",
    "initial",
    "world",
    "wind",
    "expect",
    "links",
    "events",
    "topology",
    "guidance",
    "sensors",
    "estimator",
}


def _check_keys(where: str, table: object, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table, got {table!r}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r} (accepted: {', '.join(sorted(allowed))})")
    return table


def from_dict(d: dict[str, Any], source: str = "scenario") -> Scenario:
    """Validate a parsed scenario; raise ScenarioError naming the first bad field."""
    _check_keys(source, d, _TOP)
    kw: dict[str, Any] = {}
    if "name" in d:
        if not isinstance(d["name"], str) or not d["name"] or "/" in d["name"]:
            raise ScenarioError(f"{source}: name must be a non-empty string without '/', got {d['name']!r}")
        kw["name"] = d["name"]
    if "description" in d:
        kw["description"] = str(d["description"])
    if "vehicles" in d:
        kw["vehicles"] = _integer(f"{source}: vehicles", d["vehicles"], minimum=1)
    if "seed" in d:
        kw["seed"] = _integer(f"{source}: seed", d["seed"], minimum=0)
    for key in ("duration_s", "control_rate_hz", "fdm_rate_hz", "settle_band_m", "steady_window_s"):
        if key in d:
            kw[key] = _number(f"{source}: {key}", d[key], positive=True)
    if "law" in d:
        kw["law"], kw["law_params"] = _law(source, d["law"])
    if "vehicle" in d:
        kw["vehicle"] = _vehicle(source, d["vehicle"])
    leader = dict(Scenario.leader)
    if "formation" in d:
        t = dict(
            _check_keys(
                f"{source}: [formation]",
                d["formation"],
                FORMATION_KEYS | {"speed_m_s", "altitude_m"} | _shape_keys(source, d["formation"]),
            )
        )
        for legacy in ("speed_m_s", "altitude_m"):  # the line's, from before [leader] existed
            if legacy in t:
                if legacy in d.get("leader", {}):
                    raise ScenarioError(
                        f"{source}: [formation] {legacy} and [leader] {legacy} both given; keep the [leader] one"
                    )
                leader[legacy] = t.pop(legacy)
        kw["formation"] = _formation_spec(f"{source}: [formation]", t)
    if "leader" in d:
        t = d["leader"]
        if not isinstance(t, dict):
            raise ScenarioError(f"{source}: [leader] must be a table, got {t!r}")
        if t.get("path", "line") != "line":
            leader = {}
        leader.update(t)
    kw["leader"] = tuple((k, _tupled(v)) for k, v in leader.items())
    if "events" in d:
        kw["events"] = _events(source, d["events"])
    if "guidance" in d:
        t = _check_keys(f"{source}: [guidance]", d["guidance"], {f.name for f in fields(GuidanceSettings)})
        kw["guidance"] = GuidanceSettings(
            **{k: _number(f"{source}: [guidance] {k}", v, positive=True) for k, v in t.items()}
        )
    if "topology" in d:
        t = _check_keys(f"{source}: [topology]", d["topology"], {"kind", "follows"})
        kind = t.get("kind", "follows" if "follows" in t else "star")
        if kind not in ("star", "chain", "mesh", "follows"):
            raise ScenarioError(f"{source}: [topology] kind must be star, chain, mesh or follows, got {kind!r}")
        if ("follows" in t) != (kind == "follows"):
            raise ScenarioError(f'{source}: [topology] follows = [...] goes with kind = "follows" (or no kind)')
        kw["topology"] = kind
        if "follows" in t:
            f = t["follows"]
            if not isinstance(f, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in f):
                raise ScenarioError(f"{source}: [topology] follows must be a list of vehicle numbers, got {f!r}")
            kw["follows"] = tuple(f)
    if "initial" in d:
        t = _check_keys(f"{source}: [initial]", d["initial"], {"positions_m", "spacing_m"})
        if "positions_m" in t:
            kw["initial_positions_m"] = checks.points(
                f"{source}: [initial] positions_m", t["positions_m"], error=ScenarioError
            )
        if "spacing_m" in t:
            kw["initial_spacing_m"] = _number(f"{source}: [initial] spacing_m", t["spacing_m"], minimum=0.0)
    if "world" in d:
        t = _check_keys(f"{source}: [world]", d["world"], {"origin_lat_deg", "origin_lon_deg"})
        if "origin_lat_deg" in t:
            lat = _number(f"{source}: [world] origin_lat_deg", t["origin_lat_deg"])
            if not -89.0 <= lat <= 89.0:
                raise ScenarioError(f"{source}: [world] origin_lat_deg must be within [-89, 89], got {lat}")
            kw["origin_lat_deg"] = lat
        if "origin_lon_deg" in t:
            kw["origin_lon_deg"] = _number(f"{source}: [world] origin_lon_deg", t["origin_lon_deg"])
    if "wind" in d:
        t = _check_keys(f"{source}: [wind]", d["wind"], {"speed_m_s", "from_deg", "turbulence"})
        w: dict[str, Any] = {}
        if "speed_m_s" in t:
            w["speed_m_s"] = _number(f"{source}: [wind] speed_m_s", t["speed_m_s"], minimum=0.0)
        if "from_deg" in t:
            w["from_deg"] = _number(f"{source}: [wind] from_deg", t["from_deg"])
        if "turbulence" in t:
            if t["turbulence"] not in ("none", "light", "moderate", "severe"):
                raise ScenarioError(f"{source}: [wind] turbulence must be none, light, moderate or severe")
            w["turbulence"] = t["turbulence"]
        kw["wind"] = Wind(**w)
    if "expect" in d:
        t = _check_keys(f"{source}: [expect]", d["expect"], {f.name for f in fields(Expect)})
        e: dict[str, Any] = {}
        for k, v in t.items():
            e[k] = (
                _integer(f"{source}: [expect] {k}", v, minimum=0)
                if k in ("link_loss_max", "crashes_max")
                else _number(f"{source}: [expect] {k}", v, positive=True)
            )
        kw["expect"] = Expect(**e)
    if "links" in d:
        t = _check_keys(f"{source}: [links]", d["links"], {"leader_timeout_s", "leader", "sim", "cut"})
        if "cut" in t:
            kw["links_cut"] = _cuts(f"{source}: [links] cut", t["cut"])
        if "leader_timeout_s" in t:
            kw["leader_timeout_s"] = _number(f"{source}: [links] leader_timeout_s", t["leader_timeout_s"], minimum=0.0)
        for name, allowed in (
            ("leader", {"loss", "delay_ms", "duplicate", "reorder", "outages_s"}),
            ("sim", {"loss", "duplicate"}),
        ):
            if name in t:
                kw[f"{name}_link"] = _link_spec(f"{source}: [links.{name}]", t[name], allowed)
    if "sensors" in d:
        kw["sensors"] = _sensors(f"{source}: [sensors]", d["sensors"])
    sc = Scenario(**kw)
    sc = replace(sc, **_estimator(source, d.get("estimator"), sc))
    if not isinstance(sc.vehicle, str) and len(sc.vehicle) != sc.vehicles:
        raise ScenarioError(
            f"{source}: vehicle lists {len(sc.vehicle)} airframes for {sc.vehicles} vehicles; "
            "give one airframe per vehicle, or one name for the whole fleet"
        )
    for key, n in sc.sensors.lists():
        if n != sc.vehicles:
            raise ScenarioError(
                f"{source}: [sensors] {key} lists {n} values for {sc.vehicles} vehicles: give one per vehicle"
            )
    _check_law(source, sc)
    _check_topology(source, sc)
    # Built (and so checked) once: formation_model is a cached_property, whose value lives in
    # the instance's __dict__, so a frozen dataclass can be handed it without a second build.
    sc.__dict__["formation_model"] = _formation(sc, source)
    scenario_commands.check(sc, source, ScenarioError)
    _check_motor_failures(source, sc)
    ratio = sc.fdm_rate_hz / sc.control_rate_hz
    if abs(ratio - round(ratio)) > 1e-9 or sc.fdm_rate_hz < 360.0:
        raise ScenarioError(
            f"{source}: fdm_rate_hz must be an integer multiple of control_rate_hz and at least 360 "
            f"(JSBSim's ground contacts diverge below), got {sc.fdm_rate_hz} Hz for {sc.control_rate_hz} Hz"
        )
    return sc


FORMATION_KEYS = {"shape", "eta_m", "gamma_m", "frame", "slots_m"}  # every shape's; a plug-in adds its own


def _shape_keys(where: str, t: object) -> set[str]:
    """The keys the table's shape takes beyond FORMATION_KEYS (a plug-in shape's own)."""
    if not isinstance(t, dict) or not isinstance(t.get("shape", "v"), str):
        return set()
    try:
        return shapes.own_keys(t.get("shape", "v"))
    except shapes.ShapeError as exc:
        raise ScenarioError(f"{where} [formation] {exc}") from None


def _formation_spec(where: str, t: dict[str, Any]) -> FormationSpec:
    kw: dict[str, Any] = {}
    for key in ("eta_m", "gamma_m"):
        if key in t:
            kw[key] = _number(f"{where} {key}", t[key], minimum=0.0)
    if "shape" in t:
        try:
            shapes.resolve(t["shape"])
        except shapes.ShapeError as exc:
            raise ScenarioError(f"{where} {exc}") from None
        kw["shape"] = t["shape"]
    own = sorted(set(t) - FORMATION_KEYS)
    if own:
        kw["params"] = tuple((k, _tupled(t[k])) for k in own)
    if "frame" in t:
        if t["frame"] not in ("leader", "world"):
            raise ScenarioError(f'{where} frame must be "leader" or "world", got {t["frame"]!r}')
        kw["frame"] = t["frame"]
    if "slots_m" in t:
        slots = t["slots_m"]
        if not isinstance(slots, list) or not all(isinstance(p, list) and len(p) == 3 for p in slots):
            raise ScenarioError(f"{where} slots_m must be a list of [forward, left, up] in m, got {slots!r}")
        kw["slots_m"] = tuple(tuple(_number(f"{where} slots_m[{i}]", c) for c in p) for i, p in enumerate(slots))
    spec = FormationSpec(**kw)
    if spec.shape == "custom" and not spec.slots_m:
        raise ScenarioError(f'{where} shape = "custom" needs slots_m = [[forward, left, up], ...] for vehicles 2..N')
    return spec


def _cuts(where: str, value: object) -> tuple[tuple[int, int, float, float], ...]:
    """[[from, to], ...] or [[from, to, start_s, end_s], ...]: vehicle links that carry nothing."""
    if not isinstance(value, list):
        raise ScenarioError(f"{where} must be a list of [from, to] or [from, to, start_s, end_s], got {value!r}")
    out = []
    for n, c in enumerate(value):
        if not isinstance(c, list) or len(c) not in (2, 4):
            raise ScenarioError(f"{where}[{n}] must be [from, to] or [from, to, start_s, end_s], got {c!r}")
        a, b = (_integer(f"{where}[{n}] vehicle", x, minimum=1) for x in c[:2])
        if a == b:
            raise ScenarioError(f"{where}[{n}] is a link from vehicle {a} to itself")
        t0, t1 = (
            (0.0, math.inf)
            if len(c) == 2
            else (
                _number(f"{where}[{n}] start_s", c[2], minimum=0.0),
                _number(f"{where}[{n}] end_s", c[3], minimum=0.0),
            )
        )
        if not t0 < t1:
            raise ScenarioError(f"{where}[{n}] needs start_s < end_s, got {t0:g} and {t1:g}")
        out.append((a, b, t0, t1))
    return tuple(out)


def _check_topology(source: str, sc: "Scenario") -> None:
    """`follows` names a vehicle of the fleet for each follower, and leads back to vehicle 1;
    every link [links] cut names is one the topology has."""
    for n, (a, b, _, _) in enumerate(sc.links_cut):
        if a not in sc.hears(b) or max(a, b) > sc.vehicles:
            raise ScenarioError(
                f"{source}: [links] cut[{n}]: vehicle {b} does not hear vehicle {a} in this "
                f"{sc.topology} of {sc.vehicles}, so there is no link to cut"
            )
    if sc.topology != "follows":
        return
    n = sc.vehicles
    if len(sc.follows) != n - 1:
        raise ScenarioError(
            f"{source}: [topology] follows lists {len(sc.follows)} vehicles for the {n - 1} "
            f"followers (vehicles 2..{n}), one each"
        )
    for i, f in enumerate(sc.follows, start=2):
        if not 1 <= f <= n or f == i:
            raise ScenarioError(
                f"{source}: [topology] follows[{i - 2}]: vehicle {i} follows vehicle {f}, "
                f"which is {'itself' if f == i else f'outside the fleet of {n}'}"
            )
    for i in range(2, n + 1):
        seen, j = [i], i
        while j != 1:
            j = sc.follows[j - 2]
            if j in seen:
                loop = " -> ".join(str(x) for x in seen[seen.index(j) :] + [j])
                raise ScenarioError(f"{source}: [topology] follows has a cycle: {loop} never reaches the leader")
            seen.append(j)


def _events(source: str, value: object) -> tuple[Event, ...]:
    if not isinstance(value, list):
        raise ScenarioError(f"{source}: events must be [[events]] tables, got {value!r}")
    out, last = [], -1.0
    for n, e in enumerate(value):
        where = f"{source}: events[{n}]"
        t = _check_keys(
            where,
            e,
            {"at_s", "transition_s", "path", "speed_m_s", "formation", "motor_failure", *SENSOR_FAULTS}
            | scenario_commands.KEYS,
        )
        if "at_s" not in t:
            raise ScenarioError(f"{where} needs at_s (s)")
        at = _number(f"{where} at_s", t["at_s"], minimum=0.0)
        if at < last:
            raise ScenarioError(
                f"{where} at_s = {at:g} s comes before events[{n - 1}] at {last:g} s: events must be in time order"
            )
        last = at
        kw: dict[str, Any] = {"at_s": at}
        if "transition_s" in t:
            kw["transition_s"] = _number(f"{where} transition_s", t["transition_s"], minimum=0.0)
        if "speed_m_s" in t and "command" not in t:
            kw["speed_m_s"] = _number(f"{where} speed_m_s", t["speed_m_s"], positive=True)
        kw.update(scenario_commands.parse(where, t, ScenarioError))
        for key in ("path", "formation"):
            if key in t:
                if not isinstance(t[key], dict):
                    raise ScenarioError(f"{where} {key} must be a table, got {t[key]!r}")
                kw[key] = tuple((k, _tupled(v)) for k, v in t[key].items())
        if "formation" in kw:
            _check_keys(
                f"{where} formation",
                dict(kw["formation"]),
                {"shape", "eta_m", "gamma_m", "slots_m"} | _shape_keys(f"{where} formation", dict(kw["formation"])),
            )
        if "motor_failure" in t:
            mf = _check_keys(f"{where} motor_failure", t["motor_failure"], {"vehicle", "rotor"})
            if set(mf) != {"vehicle", "rotor"}:
                raise ScenarioError(f"{where} motor_failure needs vehicle and rotor: {{ vehicle = N, rotor = R }}")
            kw["motor_failure"] = (
                _integer(f"{where} motor_failure vehicle", mf["vehicle"], minimum=1),
                _integer(f"{where} motor_failure rotor", mf["rotor"], minimum=1),
            )
        if "gnss_outage_s" in t:
            kw["gnss_outage_s"] = _number(f"{where} gnss_outage_s", t["gnss_outage_s"], positive=True)
        if "gnss_jump_m" in t:
            kw["gnss_jump_m"] = _vector(f"{where} gnss_jump_m", t["gnss_jump_m"])
        if "imu_bias_step" in t:
            b = _check_keys(f"{where} imu_bias_step", t["imu_bias_step"], {"accel_m_s2", "gyro_rad_s"})
            if not b:
                raise ScenarioError(f"{where} imu_bias_step needs accel_m_s2 = [x, y, z] or gyro_rad_s = [x, y, z]")
            kw["imu_bias_step"] = (
                _vector(f"{where} imu_bias_step accel_m_s2", b.get("accel_m_s2", [0.0, 0.0, 0.0])),
                _vector(f"{where} imu_bias_step gyro_rad_s", b.get("gyro_rad_s", [0.0, 0.0, 0.0])),
            )
        ev = Event(**kw)
        if not ev.kinds():
            raise ScenarioError(
                f"{where} changes nothing: give " + ", ".join(EVENT_KINDS[:-1]) + " or " + EVENT_KINDS[-1]
            )
        out.append(ev)
    return tuple(out)


def _vector(where: str, value: object) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise ScenarioError(f"{where} must be [x, y, z], got {value!r}")
    x, y, z = (_number(f"{where}[{j}]", c) for j, c in enumerate(value))
    return (x, y, z)


def _sensors(where: str, value: object) -> SensorsConfig:
    """[sensors]: profile (a name, or one per vehicle) and [sensors.<kind>] tables of overrides
    (each value a number, or one per vehicle)."""
    t = _check_keys(where, value, {"profile", *SENSOR_KINDS})
    profile = t.get("profile", DEFAULT_PROFILE)
    profiles = profile if isinstance(profile, list) else [profile]
    for p in profiles:
        if p not in PROFILES:
            raise ScenarioError(
                f"{where} profile must be one of {', '.join(PROFILES)} (or a list, one per vehicle), got {p!r}"
            )
    overrides = []
    for kind in SENSOR_KINDS:
        if kind in t:
            if not isinstance(t[kind], dict):
                raise ScenarioError(f"{where[:-1]}.{kind}] must be a table, got {t[kind]!r}")
            overrides.append((kind, tuple((k, _tupled(v)) for k, v in t[kind].items())))
    cfg = SensorsConfig(tuple(profile) if isinstance(profile, list) else profile, tuple(overrides))
    try:
        cfg.check(where)
    except SensorSpecError as exc:
        raise ScenarioError(str(exc)) from None
    return cfg


def _estimator(source: str, value: object, sc: Scenario) -> dict[str, Any]:
    """The resolved estimator: "truth" without sensors, the EKF by default with them."""
    sensing = sc.sensing
    if value is None:
        return {"estimator": estimators.DEFAULT_ESTIMATOR if sensing else estimators.TRUTH, "estimator_params": ()}
    if isinstance(value, str):
        value = {"name": value}
    t = value if isinstance(value, dict) else None
    if t is None or not isinstance(t.get("name"), str):
        raise ScenarioError(f'{source}: [estimator] must be a table with name = "ekf", "truth" or "module:Class"')
    name = t["name"]
    params = tuple(sorted((k, _tupled(v)) for k, v in t.items() if k != "name"))
    if name == estimators.TRUTH:
        if sensing:
            raise ScenarioError(
                f'{source}: [estimator] name = "truth" reads the true state, but [sensors] gives the vehicles '
                'sensors to fly on: use "ekf" (the default with sensors) or your own, or profile = "truth"'
            )
        if params:
            raise ScenarioError(f"{source}: [estimator] truth takes no keys, got {params[0][0]!r}")
        return {"estimator": name, "estimator_params": ()}
    if not sensing:
        raise ScenarioError(
            f"{source}: [estimator] {name!r} has nothing to estimate from: the vehicles carry no sensors "
            '([sensors] profile = "truth", the default); give a profile (mocap, rtk, gnss)'
        )
    for i in range(1, sc.vehicles + 1):
        spec = sc.sensors_for(i)
        if spec.active:
            try:
                estimators.build(name, dict(params), estimators.EstimatorSetup(i, sc.control_rate_hz, 9.8, spec))
            except estimators.EstimatorError as exc:
                raise ScenarioError(f"{source}: {exc}") from None
    return {"estimator": name, "estimator_params": params}


def _check_motor_failures(source: str, sc: "Scenario") -> None:
    for n, ev in enumerate(sc.events):
        if ev.motor_failure is None:
            continue
        v, rotor = ev.motor_failure
        if v > sc.vehicles:
            raise ScenarioError(
                f"{source}: events[{n}] motor_failure is for vehicle {v}, but the fleet has {sc.vehicles}"
            )
        rotors = len(aircraft_model.load(sc.airframe(v)).rotors)
        if rotor > rotors:
            raise ScenarioError(
                f"{source}: events[{n}] motor_failure rotor {rotor}: vehicle {v}'s "
                f"{sc.airframe(v)} has rotors 1 to {rotors}"
            )


def _formation(sc: "Scenario", source: str) -> Formation:
    """The scenario's path and slots, checked: fields, turns within the airframes' tilt, separation."""
    models = [aircraft_model.load(n) for n in sorted(set(sc.airframes))]
    accel = min(paths.turn_allowance(m.world.g0_m_s2, Limits.from_spec(m.spec).phi_max_rad) for m in models)
    try:
        slots = sc.formation.slots(sc.vehicles)
        reach = max(math.hypot(s[0], s[1]) for s in slots) if sc.formation.frame == "leader" else 0.0
        path = paths.from_table(dict(sc.leader), sc.initial_position(1), accel, reach, sc.duration_s)
        f = Formation(path, sc.formation, sc.vehicles)
    except (paths.PathError, shapes.ShapeError) as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    every_slots = [f.slots]
    for n, ev in enumerate(sc.events):
        where = f"{source}: events[{n}]"
        try:
            if ev.path is not None:
                new = paths.from_table(
                    dict(ev.path), f.path.sample(ev.at_s).r, accel, reach, max(0.0, sc.duration_s - ev.at_s)
                )
                f.path = paths.Blend(f.path, paths.Shifted(new, ev.at_s), ev.at_s, ev.transition_s)
            if ev.speed_m_s is not None:
                now = paths.nominal_speed(f.path)
                if now <= 0:
                    raise paths.PathError(
                        "speed_m_s: the path is not moving, so it has no speed to change; give a path instead"
                    )
                f.path = paths.Respeeded(f.path, ev.at_s, ev.speed_m_s / now, ev.transition_s)
                if hasattr(f.path.path, "check_turns") and ev.speed_m_s > now:
                    _check_faster(f.path, ev, accel)
            if ev.formation is not None:
                change = {k: _listed(v) for k, v in ev.formation}
                base = sc.formation.table()
                if change.get("shape", sc.formation.shape) != sc.formation.shape:  # a new shape: its own keys only
                    base = {k: v for k, v in base.items() if k in FORMATION_KEYS}
                spec = _formation_spec(f"{where} formation", {**base, **change})
                every_slots.append(f.reshape(ev.at_s, ev.transition_s, spec))
        except (paths.PathError, shapes.ShapeError) as exc:
            raise ScenarioError(f"{where}: {str(exc).replace('[leader] ', '')}") from None
    sep = sc.expect.min_separation_m
    sizes = [aircraft_model.load(sc.airframe(v)).size_m for v in range(1, sc.vehicles + 1)]
    for n, slots in enumerate(every_slots):
        where = "[formation]" if n == 0 else f"the formation of events (change {n})"
        if sep is not None:
            d, i, j = shapes.closest_pair(slots)
            if d < sep:
                raise ScenarioError(
                    f"{source}: {where}: the slots of vehicles {i} and {j} are {d:.2f} m apart, "
                    f"closer than [expect] min_separation_m = {sep} m"
                )
            continue
        touching = shapes.touching_pair(slots, sizes)
        if touching is not None:  # without a stated separation, the airframes' own size is the least
            d, i, j = touching
            raise ScenarioError(
                f"{source}: {where}: the slots of vehicles {i} and {j} are {d:.2f} m apart, closer than the "
                f"{sizes[i - 1] + sizes[j - 1]:.2f} m their airframes need ({sc.airframe(i)} {sizes[i - 1]:.3f} m + "
                f"{sc.airframe(j)} {sizes[j - 1]:.3f} m: arm plus propeller radius); space them out, or state "
                "[expect] min_separation_m to fly them"
            )
    return f


def _check_faster(path: paths.LeaderPath, ev: Event, accel: float) -> None:
    """A speed-up must keep the path's turns within the allowance: sampled over a minute after it."""
    worst = max(math.hypot(*path.sample(ev.at_s + ev.transition_s + k * 0.25).a[:2]) for k in range(240))
    speed = ev.speed_m_s if ev.speed_m_s is not None else 0.0  # only a change of speed is checked here
    if worst > accel * 1.0001:
        raise paths.PathError(
            f"speed_m_s {speed:g} m/s turns at {worst:.2f} m/s^2, more than the "
            f"airframe's {accel:.2f} m/s^2: try {speed * math.sqrt(accel / worst):.2f} m/s"
        )


def _law(source: str, value: object) -> tuple[str, tuple[tuple[str, Any], ...]]:
    """`law = "name"` or `[law] name = "..."` plus the law's own keys."""
    if isinstance(value, str):
        return value, ()
    if not isinstance(value, dict) or not isinstance(value.get("name"), str):
        raise ScenarioError(
            f'{source}: law must be a name, module:Class, or a [law] table with name = "..." '
            f"and the law's own keys; got {value!r}"
        )
    params = {k: v for k, v in value.items() if k != "name"}
    return value["name"], tuple(sorted(params.items()))


def _vehicle(source: str, value: object) -> str | tuple[str, ...]:
    """`vehicle = "name"` for the fleet or `vehicle = ["a", "b", ...]`, one per vehicle."""
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ScenarioError(f"{source}: vehicle must be an airframe name or a list of them, got {value!r}")
    known = aircraft_model.airframes()
    for n in names:
        if n not in known:
            raise ScenarioError(f"{source}: vehicle: no airframe {n!r} (the airframes are {', '.join(known)})")
    return value if isinstance(value, str) else tuple(str(n) for n in names)


def _check_law(source: str, sc: Scenario) -> None:
    """The law resolves and accepts its parameters on every airframe of the fleet."""
    for name in sorted(set(sc.airframes)):
        try:
            registry.build(sc.law, sc.law_params_dict, Airframe.from_model(aircraft_model.load(name)))
        except registry.LawError as exc:
            raise ScenarioError(f"{source}: law {sc.law!r}: {exc}") from None
        except aircraft_model.ModelError as exc:
            raise ScenarioError(f"{source}: vehicle {name!r}: {exc}") from None


def _link_spec(where: str, table: object, allowed: set[str]) -> LinkFaultSpec:
    t = _check_keys(where, table, allowed)
    kw: dict[str, Any] = {}
    for key in ("loss", "duplicate", "reorder"):
        if key in t:
            v = _number(f"{where} {key}", t[key], minimum=0.0)
            if v > 1.0:
                raise ScenarioError(f"{where} {key} is a probability in [0, 1], got {v}")
            kw[key] = v
    if "delay_ms" in t:
        kw["delay_ms"] = _number(f"{where} delay_ms", t["delay_ms"], minimum=0.0)
    if "outages_s" in t:
        windows = t["outages_s"]
        if not isinstance(windows, list):
            raise ScenarioError(f"{where} outages_s must be a list of [start, end] windows in s")
        out = []
        for i, w in enumerate(windows):
            if not isinstance(w, list) or len(w) != 2:
                raise ScenarioError(f"{where} outages_s[{i}] must be [start, end] in s, got {w!r}")
            a, b = (_number(f"{where} outages_s[{i}]", x, minimum=0.0) for x in w)
            if not a < b:
                raise ScenarioError(f"{where} outages_s[{i}] must start before it ends, got [{a}, {b}]")
            out.append((a, b))
        kw["outages_s"] = tuple(out)
    return LinkFaultSpec(**kw)


def motor_failure_option(text: str) -> tuple[int, int, float]:
    """The launcher's --motor-failure V:R@T as (vehicle V, rotor R, T s)."""
    v, colon, rest = text.partition(":")
    r, at, t = rest.partition("@")
    try:
        out = (int(v), int(r), float(t))
    except ValueError:
        out = None
    if not (colon and at) or out is None or out[0] < 1 or out[1] < 1 or not (math.isfinite(out[2]) and out[2] >= 0):
        raise ScenarioError(f"--motor-failure must be V:R@T (vehicle:rotor@time in s, e.g. 2:3@8), got {text!r}")
    return out


def motor_failure_options(items: Iterable[str | tuple[int, int, float]]) -> list[tuple[int, int, float]] | None:
    """Options' motor failures, each "V:R@T" or (V, R, T), as (V, R, T); None for none."""
    return [
        motor_failure_option(x) if isinstance(x, str) else (int(x[0]), int(x[1]), float(x[2])) for x in items
    ] or None


def set_field(
    d: dict[str, Any], name: str, value: object, where: str = "", error: type[Exception] = ScenarioError
) -> None:
    """Set a dotted field ("wind.speed_m_s", "vehicles", "links.leader.loss") of a resolved
    scenario dict (Scenario.to_dict()) to value; `error` naming the field when the scenario
    has no such field. `law` takes a name (its parameters dropped) or a [law] table."""
    if name == "law":
        d["law"] = {"name": value} if isinstance(value, str) else value
        return
    parts = name.split(".")
    table = d
    if parts[0] in ("sensors", "estimator") and len(parts) > 1:  # tables a resolved scenario may leave out
        d.setdefault(parts[0], {"profile": DEFAULT_PROFILE} if parts[0] == "sensors" else {"name": "ekf"})
        if parts[0] == "sensors" and len(parts) == 3 and parts[1] in SENSOR_KINDS:
            d["sensors"].setdefault(parts[1], {})
    for k, part in enumerate(parts[:-1]):
        if part not in table or not isinstance(table[part], dict):
            raise error(f"{where}{name!r}: the scenario has no table {'.'.join(parts[: k + 1])!r}")
        table = table[part]
    leaf = parts[-1]
    if leaf not in table and not (parts[:-1] and parts[0] in ("expect", "guidance", "sensors", "estimator")):
        raise error(
            f"{where}{name!r}: the scenario has no field {leaf!r}"
            + (f" in {'.'.join(parts[:-1])!r}" if parts[:-1] else "")
            + f" (it has: {', '.join(sorted(table))})"
        )
    table[leaf] = value


def with_overrides(sc: Scenario, **changes: Any) -> Scenario:
    """A copy with some fields replaced, validated again (command-line options)."""
    d = sc.to_dict()
    for key, value in changes.items():
        if value is None:
            continue
        if key == "wind_speed_m_s":
            d["wind"]["speed_m_s"] = value
        elif key == "wind_from_deg":
            d["wind"]["from_deg"] = value
        elif key == "turbulence":
            d["wind"]["turbulence"] = value
        elif key in ("link_loss", "link_delay_ms", "link_duplicate", "link_reorder"):
            d["links"]["leader"][key[len("link_") :]] = value
        elif key == "leader_timeout_s":
            d["links"]["leader_timeout_s"] = value
        elif key == "topology":
            d["topology"] = {"kind": value}
        elif key == "motor_failures":  # (vehicle, rotor, at_s), each an [[events]] motor_failure
            added = [{"at_s": t, "motor_failure": {"vehicle": v, "rotor": r}} for v, r, t in value]
            d["events"] = sorted(d.get("events", []) + added, key=lambda e: e["at_s"])
        elif key == "sensors":  # a profile for the fleet; the estimator resolves again unless it was named
            d["sensors"] = {"profile": value}
            if d.get("estimator", {}).get("name") in (estimators.TRUTH, estimators.DEFAULT_ESTIMATOR):
                if len(d["estimator"]) == 1:
                    del d["estimator"]
        elif key == "law":  # a new law does not inherit the parameters of another one
            d["law"] = value if value == d["law"]["name"] else {"name": value}
        else:
            d[key] = value
    return from_dict(d, source="options")
