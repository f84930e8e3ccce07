"""Every key a scenario file may hold: its table, type, unit, default, what it accepts, and
what it means. docs/scenarios.md's reference is rendered from this list
(`python -m analysis.docref`), and tests/test_docs_reference.py holds it to the validator
(controllers/scenario.py): the keys each table accepts, and the defaults it resolves.

A row's `default` is the value a resolved scenario holds when the key is left out;
REQUIRED marks a key that must be given, NOT_SET one whose absence means "none"
(an [expect] key that is not checked, an event's optional change).
"""

from __future__ import annotations

from dataclasses import fields
from typing import NamedTuple

from controllers import sensors as _sensors


class Marker(str):
    """REQUIRED or NOT_SET: a default that is not a value."""


REQUIRED = Marker("required")
NOT_SET = Marker("not set")


class Key(NamedTuple):
    table: str  # "" for the top level; "leader.line" for [leader] with path = "line"; "events" for [[events]]
    key: str
    type: str
    unit: str
    default: object
    accepts: str
    meaning: str


P = "> 0"
NN = ">= 0"
POINT = "[x, y, z]"

KEYS: tuple[Key, ...] = (
    # --- the top level -------------------------------------------------------------------
    Key("", "name", "string", "", "paper_triangle", "non-empty, no `/`", "the run folder's name starts with it"),
    Key("", "description", "string", "", "", "any", "one line for people; not used by the flight"),
    Key("", "vehicles", "integer", "", 3, ">= 1", "the fleet's size; vehicle 1 leads"),
    Key("", "duration_s", "number", "s", 20.0, P, "the flight's simulated length"),
    Key(
        "",
        "law",
        "string or table",
        "",
        "tracking",
        "a registered name, `module:Class`, or a [law] table",
        "the position law (docs/laws.md)",
    ),
    Key(
        "",
        "vehicle",
        "string or list of strings",
        "",
        "gyro200_x8",
        "an airframe of aircraft/, or one per vehicle",
        "the airframes (docs/airframes.md)",
    ),
    Key(
        "", "seed", "integer", "", 0, ">= 0", "seeds the link faults and turbulence: same seed, same bytes in lockstep"
    ),
    Key("", "control_rate_hz", "number", "Hz", 90.0, P, "the controllers' rate (one lockstep frame a period)"),
    Key(
        "",
        "fdm_rate_hz",
        "number",
        "Hz",
        360.0,
        ">= 360, an integer multiple of control_rate_hz",
        "JSBSim's step rate (its ground contacts diverge below 360 Hz)",
    ),
    Key("", "settle_band_m", "number", "m", 0.05, P, "I_a within this is settled (`settle_time_s`)"),
    Key(
        "",
        "steady_window_s",
        "number",
        "s",
        5.0,
        P,
        "`steady_error_m` is I_a's largest value over the flight's last window",
    ),
    Key("", "leader", "table", "", "a line", "see [leader]", "the leader's path"),
    Key("", "formation", "table", "", "a V", "see [formation]", "the followers' slots"),
    Key("", "initial", "table", "", "a line", "see [initial]", "where the vehicles start"),
    Key("", "world", "table", "", "ITA", "see [world]", "where the scenario's origin is on the planet"),
    Key("", "wind", "table", "", "calm", "see [wind]", "the wind"),
    Key("", "expect", "table", "", "crashes_max = 0", "see [expect]", "what `--check` and CI hold the flight to"),
    Key("", "links", "table", "", "clean", "see [links]", "faults on the vehicle and sim links"),
    Key("", "events", "array of tables", "", "none", "see [[events]], in time order", "timed changes"),
    Key("", "topology", "table", "", "star", "see [topology]", "who hears whom"),
    Key("", "guidance", "table", "", "the defaults below", "see [guidance]", "how commanded flight flies"),
    Key("", "sensors", "table", "", "truth", "see [sensors]", "what each vehicle senses (docs/sensors.md)"),
    Key(
        "",
        "estimator",
        "string or table",
        "",
        "truth",
        "see [estimator]",
        "what turns the sensors' readings into the state the law sees",
    ),
    # --- [law] --------------------------------------------------------------------------
    Key(
        "law",
        "name",
        "string",
        "",
        REQUIRED,
        "a registered name or `module:Class`",
        "the law; the table's other keys are the law's own parameters (docs/laws.md)",
    ),
    # --- [leader], every path -----------------------------------------------------------
    Key(
        "leader",
        "path",
        "string",
        "",
        "line",
        "line, waypoints, circle, figure8, or module:Class",
        "the kind of path; the keys below are its own",
    ),
    Key("leader", "yaw", "string", "", "path", "path, fixed", "face the direction of travel, or hold `yaw_deg`"),
    Key(
        "leader",
        "yaw_deg",
        "number",
        "deg",
        NOT_SET,
        'any (needed with yaw = "fixed")',
        "compass heading, clockwise from north",
    ),
    Key("leader.line", "speed_m_s", "number", "m/s", 0.5, NN, "Eq. 31's lambda"),
    Key("leader.line", "heading_deg", "number", "deg", 90.0, "any", "compass heading, clockwise from north (90: east)"),
    Key("leader.line", "altitude_m", "number", "m", 2.0, "any", "Eq. 31's h, above the ground"),
    Key(
        "leader.waypoints",
        "waypoints_m",
        "list of " + POINT,
        "m, ENU",
        REQUIRED,
        "2 or more, one altitude",
        "straight legs, corners turned smoothly",
    ),
    Key("leader.waypoints", "speed_m_s", "number", "m/s", 0.5, NN, "along the legs"),
    Key("leader.waypoints", "loop", "boolean", "", False, "true, false", "back to the first waypoint and round again"),
    Key(
        "leader.circle", "center_m", POINT, "m, ENU", REQUIRED, "finite", "the circle's centre (its z is the altitude)"
    ),
    Key("leader.circle", "radius_m", "number", "m", REQUIRED, P, "from the point nearest the leader's start"),
    Key("leader.circle", "speed_m_s", "number", "m/s", 0.5, NN, "along the circle"),
    Key("leader.circle", "clockwise", "boolean", "", False, "true, false", "seen from above"),
    Key("leader.figure8", "center_m", POINT, "m, ENU", REQUIRED, "finite", "the crossing point"),
    Key("leader.figure8", "size_m", "number", "m", REQUIRED, P, "east-west length of a lemniscate of Gerono"),
    Key("leader.figure8", "period_s", "number", "s", REQUIRED, P, "one lap"),
    # --- [formation] --------------------------------------------------------------------
    Key(
        "formation",
        "shape",
        "string",
        "",
        "v",
        "v, line, column, diamond, ring, grid, custom, or module:Class",
        "the slots' pattern; a plug-in shape adds its own keys",
    ),
    Key(
        "formation",
        "frame",
        "string",
        "",
        "world",
        "world, leader",
        "slots fixed in the world, or turning with the leader",
    ),
    Key("formation", "eta_m", "number", "m", 2.6, NN, "longitudinal spacing"),
    Key("formation", "gamma_m", "number", "m", 1.5, NN, "lateral spacing"),
    Key(
        "formation",
        "slots_m",
        "list of [forward, left, up]",
        "m",
        NOT_SET,
        "one per follower (vehicles 2..N)",
        'the slots of shape = "custom"',
    ),
    Key("formation", "speed_m_s", "number", "m/s", NOT_SET, NN, "older spelling of [leader] speed_m_s (a line's)"),
    Key("formation", "altitude_m", "number", "m", NOT_SET, "any", "older spelling of [leader] altitude_m (a line's)"),
    # --- [initial] ----------------------------------------------------------------------
    Key(
        "initial",
        "positions_m",
        "list of " + POINT,
        "m, ENU",
        [[0.0, 0.0, 2.0], [-2.0, 0.0, 2.0], [-4.0, 0.0, 2.0]],
        "finite",
        "the first vehicles' starts; the rest continue the line behind",
    ),
    Key(
        "initial", "spacing_m", "number", "m", 2.0, NN, "the spacing of the vehicles not listed, behind the last listed"
    ),
    # --- [world] ------------------------------------------------------------------------
    Key("world", "origin_lat_deg", "number", "deg", -23.2102, "[-89, 89]", "latitude of the scenario's origin"),
    Key("world", "origin_lon_deg", "number", "deg", -45.8757, "any", "longitude of the scenario's origin"),
    # --- [wind] -------------------------------------------------------------------------
    Key("wind", "speed_m_s", "number", "m/s", 0.0, NN, "the mean wind"),
    Key("wind", "from_deg", "number", "deg", 0.0, "any", "where it blows from, clockwise from north"),
    Key(
        "wind",
        "turbulence",
        "string",
        "",
        "none",
        "none, light, moderate, severe",
        "JSBSim's turbulence on top of the mean",
    ),
    # --- [expect] -----------------------------------------------------------------------
    Key("expect", "steady_error_max_m", "number", "m", NOT_SET, P, "`steady_error_m` must stay below"),
    Key("expect", "settle_time_max_s", "number", "s", NOT_SET, P, "`settle_time_s` must stay below"),
    Key("expect", "link_loss_max", "integer", "", NOT_SET, ">= 0", "samples the vehicle links may lose"),
    Key("expect", "max_tilt_deg", "number", "deg", NOT_SET, P, "the largest tilt allowed"),
    Key(
        "expect",
        "min_separation_m",
        "number",
        "m",
        NOT_SET,
        P,
        "the closest two vehicles may come; also refuses slots closer. Not set: slots closer than two airframes' "
        "size (arm plus propeller radius, each) are refused",
    ),
    Key("expect", "crashes_max", "integer", "", 0, ">= 0", "crashes a flight may have"),
    Key(
        "expect",
        "estimation_error_rms_max_m",
        "number",
        "m",
        NOT_SET,
        P,
        "`estimation_error_rms_m` must stay below (fails with the truth profile: no estimate)",
    ),
    Key("expect", "estimation_error_max_max_m", "number", "m", NOT_SET, P, "`estimation_error_max_m` must stay below"),
    Key(
        "expect", "nees_max", "number", "", NOT_SET, P, "the flight's mean position NEES (`nees.mean`) must stay below"
    ),
    # --- [links] ------------------------------------------------------------------------
    Key(
        "links",
        "leader_timeout_s",
        "number",
        "s",
        0.5,
        NN,
        "a follower holds its slot when the vehicle it follows is silent this long; 0 disables",
    ),
    Key(
        "links",
        "cut",
        "list of [from, to] or [from, to, start_s, end_s]",
        "s",
        NOT_SET,
        "links the topology has; start_s < end_s",
        "vehicle links that carry nothing (for the whole flight, or from start_s to end_s)",
    ),
    Key(
        "links",
        "leader",
        "table",
        "",
        "clean",
        "see [links.leader]",
        "faults on every vehicle link (LOCAL_POSITION_NED)",
    ),
    Key("links", "sim", "table", "", "clean", "see [links.sim]", "faults on every controller-sim link (X-Plane UDP)"),
    Key("links.leader", "loss", "number", "", 0.0, "[0, 1]", "probability a sample is lost"),
    Key("links.leader", "delay_ms", "number", "ms", 0.0, NN, "added latency"),
    Key("links.leader", "duplicate", "number", "", 0.0, "[0, 1]", "probability a sample arrives twice"),
    Key("links.leader", "reorder", "number", "", 0.0, "[0, 1]", "probability a sample is held 1-3 periods more"),
    Key(
        "links.leader",
        "outages_s",
        "list of [start, end]",
        "s",
        [],
        "start < end, each >= 0",
        "windows of simulated time when nothing gets through",
    ),
    Key("links.sim", "loss", "number", "", 0.0, "[0, 1]", "probability a datagram is lost"),
    Key("links.sim", "duplicate", "number", "", 0.0, "[0, 1]", "probability a datagram arrives twice"),
    # --- [topology] ---------------------------------------------------------------------
    Key("topology", "kind", "string", "", "star", "star, chain, mesh, follows", "who hears and follows whom"),
    Key(
        "topology",
        "follows",
        "list of integers",
        "",
        NOT_SET,
        "one per follower, each chain back to vehicle 1",
        'kind = "follows": the vehicle each of vehicles 2..N follows',
    ),
    # --- [guidance] ---------------------------------------------------------------------
    Key("guidance", "cruise_m_s", "number", "m/s", 2.0, P, "goto and mission speed until a change of speed"),
    Key("guidance", "accel_m_s2", "number", "m/s^2", 1.0, P, "the most a commanded move accelerates"),
    Key("guidance", "max_goto_m", "number", "m", 500.0, P, "no goto or mission item farther from the start"),
    Key("guidance", "land_speed_m_s", "number", "m/s", 0.7, P, "descent speed when landing"),
    Key("guidance", "offboard_timeout_s", "number", "s", 0.5, P, "offboard holds after this long without a setpoint"),
    Key("guidance", "rejoin_s", "number", "s", 4.0, P, "the shortest blend back into the formation"),
    Key(
        "guidance",
        "landed_below_m",
        "number",
        "m",
        0.3,
        P,
        "below this, slower than 0.2 m/s for 1 s, a landing is done",
    ),
    # --- [[events]] ---------------------------------------------------------------------
    Key("events", "at_s", "number", "s", REQUIRED, ">= 0, in time order", "when the event happens"),
    Key("events", "transition_s", "number", "s", 2.0, NN, "how long a change of path, speed or shape takes"),
    Key("events", "path", "table", "", NOT_SET, "a [leader] table", "a new path, from where the leader's reference is"),
    Key(
        "events",
        "speed_m_s",
        "number",
        "m/s",
        NOT_SET,
        P,
        'the path\'s new speed (ramped); with command = "speed" or "goto", the command\'s speed',
    ),
    Key("events", "formation", "table", "", NOT_SET, "see [[events]] formation", "a new shape or spacing"),
    Key(
        "events",
        "command",
        "string",
        "",
        NOT_SET,
        "goto, hold, land, formation, speed, mission_start",
        "what a ground station sends, through the same code (docs/ground-station.md)",
    ),
    Key(
        "events",
        "to_m",
        POINT,
        "m, ENU",
        NOT_SET,
        'finite (command = "goto")',
        "the goto's target in the scenario's frame",
    ),
    Key(
        "events",
        "lat_deg",
        "number",
        "deg",
        NOT_SET,
        'finite (command = "goto", with lon_deg and alt_m)',
        "the goto's latitude",
    ),
    Key("events", "lon_deg", "number", "deg", NOT_SET, 'finite (command = "goto")', "the goto's longitude"),
    Key("events", "alt_m", "number", "m", NOT_SET, 'finite (command = "goto")', "the goto's altitude above the ground"),
    Key("events", "mission", "list of " + POINT, "m, ENU", NOT_SET, "finite", "waypoints uploaded, then started"),
    Key(
        "events",
        "param",
        "table of NAME = number",
        "",
        NOT_SET,
        "the ground-station parameters",
        "parameters set (every vehicle by default)",
    ),
    Key(
        "events",
        "vehicle",
        "integer or list of integers",
        "",
        NOT_SET,
        ">= 1",
        "whom command, mission and param are for (the leader by default; every vehicle for param)",
    ),
    Key("events", "motor_failure", "table", "", NOT_SET, "see [[events]] motor_failure", "a rotor that stops"),
    Key(
        "events",
        "gnss_outage_s",
        "number",
        "s",
        NOT_SET,
        P,
        "the GNSS has no fix for this long (the vehicles `vehicle` names; every vehicle by default)",
    ),
    Key(
        "events",
        "imu_bias_step",
        "table",
        "",
        NOT_SET,
        "see [[events]] imu_bias_step",
        "the IMU's biases step (the vehicles `vehicle` names; every vehicle by default)",
    ),
    Key(
        "events",
        "gnss_jump_m",
        POINT,
        "m, ENU",
        NOT_SET,
        "finite",
        "the GNSS position jumps by this (added to its correlated error, which then decays)",
    ),
    Key("events.formation", "shape", "string", "", "the scenario's", "as [formation] shape", "the new shape"),
    Key("events.formation", "eta_m", "number", "m", "the scenario's", NN, "the new longitudinal spacing"),
    Key("events.formation", "gamma_m", "number", "m", "the scenario's", NN, "the new lateral spacing"),
    Key(
        "events.formation",
        "slots_m",
        "list of [forward, left, up]",
        "m",
        "the scenario's",
        "one per follower",
        "the new custom slots",
    ),
    Key("events.motor_failure", "vehicle", "integer", "", REQUIRED, "1..vehicles", "whose rotor"),
    Key("events.motor_failure", "rotor", "integer", "", REQUIRED, "1..its rotors", "which rotor (`rotorN` in its XML)"),
    Key(
        "events.imu_bias_step",
        "accel_m_s2",
        POINT,
        "m/s^2, body FLU",
        [0.0, 0.0, 0.0],
        "finite",
        "added to the accelerometer's bias",
    ),
    Key(
        "events.imu_bias_step",
        "gyro_rad_s",
        POINT,
        "rad/s, body FLU",
        [0.0, 0.0, 0.0],
        "finite",
        "added to the gyro's bias",
    ),
    # --- [sensors] ----------------------------------------------------------------------
    Key(
        "sensors",
        "profile",
        "string or list of strings",
        "",
        "truth",
        "truth, mocap, rtk, gnss; or one per vehicle",
        "the sensors and their datasheet figures (docs/sensors.md); truth: none, the law reads the true state",
    ),
    *(
        Key(
            "sensors",
            kind,
            "table",
            "",
            "the profile's",
            f"see [sensors.{kind}]",
            f"the {kind}'s parameters, overridden",
        )
        for kind in _sensors.KINDS
    ),
    *(
        Key(
            f"sensors.{kind}",
            f.name,
            "integer" if f.type in ("int", int) else "number",
            _sensors.unit_of(f.name),
            "the profile's",
            "a number, or one per vehicle",
            _sensors.MEANINGS[f.name],
        )
        for kind, cls in _sensors.KINDS.items()
        for f in fields(cls)
    ),
    # --- [estimator] --------------------------------------------------------------------
    Key(
        "estimator",
        "name",
        "string",
        "",
        "truth",
        "truth (without sensors), ekf (the default with sensors), or module:Class",
        "the estimator; the table's other keys are its own (docs/sensors.md has the ekf's)",
    ),
)

TITLES = {
    "": "The top level",
    "law": "`[law]`",
    "leader": "`[leader]`, every path",
    "leader.line": '`[leader]` with `path = "line"` (the default)',
    "leader.waypoints": '`[leader]` with `path = "waypoints"`',
    "leader.circle": '`[leader]` with `path = "circle"`',
    "leader.figure8": '`[leader]` with `path = "figure8"`',
    "formation": "`[formation]`",
    "initial": "`[initial]`",
    "world": "`[world]`",
    "wind": "`[wind]`",
    "expect": "`[expect]`",
    "links": "`[links]`",
    "links.leader": "`[links.leader]`",
    "links.sim": "`[links.sim]`",
    "topology": "`[topology]`",
    "guidance": "`[guidance]`",
    "events": "`[[events]]`",
    "events.formation": "`[[events]]` `formation = { ... }`",
    "events.motor_failure": "`[[events]]` `motor_failure = { ... }`",
    "events.imu_bias_step": "`[[events]]` `imu_bias_step = { ... }`",
    "sensors": "`[sensors]`",
    **{f"sensors.{kind}": f"`[sensors.{kind}]`" for kind in _sensors.KINDS},
    "estimator": "`[estimator]`",
}


def tables() -> list[str]:
    """The tables, in the reference's order."""
    return list(dict.fromkeys(k.table for k in KEYS))


def keys_of(table: str) -> list[str]:
    return [k.key for k in KEYS if k.table == table]
