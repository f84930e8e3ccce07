"""The commands a scenario's [[events]] carry, as the per-vehicle step's records.

The same records a ground station's commands become (nodes/gcs_commands.py), handled
by the same code (VehicleStep.command), so command handling flies deterministically in
lockstep. Keys of an event, besides at_s:
- command = "goto" | "hold" | "land" | "formation" | "speed" | "mission_start"
  - goto: to_m = [x, y, z] (m, ENU, the scenario's frame: east, north, up from the origin on
    the ground), or lat_deg, lon_deg and alt_m (m above the ground); speed_m_s optional;
  - speed: speed_m_s, the cruise speed (the leader's path speed while in formation);
- mission = [[x, y, z], ...] (m, ENU): uploaded, then started;
- param = { NAME = value, ... } (controllers/params.py has the names and ranges);
- vehicle = N or [N, ...]: the vehicles it is for. By default the leader for a command or a
  mission, every vehicle for param.
"""

from __future__ import annotations

from typing import Any

from bridge import checks
from bridge.frames import LocalTangentFrame
from controllers import guidance
from controllers.step import SetParam

COMMANDS = ("goto", "hold", "land", "formation", "speed", "mission_start")
COMMAND_KEYS = {"to_m", "lat_deg", "lon_deg", "alt_m", "speed_m_s"}
KEYS = {"command", "mission", "param", "vehicle"} | COMMAND_KEYS


def parse(where: str, t: dict[str, Any], vehicles_error: type[Exception]) -> dict[str, Any]:
    """The command fields of one [[events]] table, checked, as Event keyword arguments."""
    err = vehicles_error

    def number(name: str, value: object, **kw: Any) -> float:
        return checks.number(f"{where} {name}", value, error=err, **kw)

    kw: dict[str, Any] = {}
    if "command" in t:
        name = t["command"]
        if name not in COMMANDS:
            raise err(f"{where} command must be one of {', '.join(COMMANDS)}, got {name!r}")
        args = {k: t[k] for k in COMMAND_KEYS if k in t}
        if name == "goto":
            local, geo = "to_m" in args, [k for k in ("lat_deg", "lon_deg", "alt_m") if k in args]
            if local == bool(geo) or (geo and len(geo) != 3):
                raise err(
                    f'{where} command = "goto" needs to_m = [x, y, z] (m, ENU) or lat_deg, lon_deg '
                    "and alt_m, one of the two"
                )
            if local:
                p = args["to_m"]
                if not isinstance(p, list) or len(p) != 3:
                    raise err(f"{where} to_m must be [x, y, z] in m, got {p!r}")
                args["to_m"] = tuple(number("to_m", x) for x in p)
            for k in geo:
                args[k] = number(k, args[k])
        elif name == "speed":
            if "speed_m_s" not in args:
                raise err(f'{where} command = "speed" needs speed_m_s')
        extra = sorted(
            set(args) - ({"speed_m_s"} | ({"to_m", "lat_deg", "lon_deg", "alt_m"} if name == "goto" else set()))
        )
        if extra:
            raise err(f'{where} command = "{name}" takes no {extra[0]}')
        if "speed_m_s" in args:
            args["speed_m_s"] = number("speed_m_s", args["speed_m_s"], positive=True)
        kw["command"] = (("name", name),) + tuple(sorted(args.items()))
    elif (COMMAND_KEYS - {"speed_m_s"}) & set(t):
        raise err(f'{where} {sorted((COMMAND_KEYS - {"speed_m_s"}) & set(t))[0]} goes with command = "goto"')
    if "mission" in t:
        kw["mission"] = checks.points(f"{where} mission", t["mission"], error=err)
    if "param" in t:
        p = t["param"]
        if not isinstance(p, dict) or not p:
            raise err(f"{where} param must be a table of NAME = value")
        kw["param"] = tuple(sorted((str(k), number(f"param {k}", v)) for k, v in p.items()))
    if "vehicle" in t:
        v = t["vehicle"]
        vs = [v] if isinstance(v, int) and not isinstance(v, bool) else v
        if (
            not isinstance(vs, list)
            or not vs
            or not all(isinstance(x, int) and not isinstance(x, bool) and x >= 1 for x in vs)
        ):
            raise err(f"{where} vehicle must be a vehicle number or a list of them, got {v!r}")
        kw["vehicle"] = tuple(vs)
    return kw


# The scenario and its events are typed Any here: controllers/scenario.py imports this module, so
# this one does not import it back (the imports run one way).


def targets(ev: Any, vehicles: int) -> tuple[int, ...]:
    """The vehicles an event's commands are for."""
    if ev.vehicle is not None:
        return tuple(ev.vehicle)
    if ev.command is None and ev.mission is None:
        return tuple(range(1, vehicles + 1))
    return (1,)


def commands_for(sc: Any, vehicle: int, tangent: LocalTangentFrame) -> list[tuple[float, object]]:
    """(at_s, command record) of every event for this vehicle, in time order."""
    out: list[tuple[float, object]] = []
    for ev in sc.events:
        if vehicle not in targets(ev, sc.vehicles):
            continue
        if ev.param is not None:
            out.extend((ev.at_s, SetParam(k, v)) for k, v in ev.param)
        if ev.mission is not None:
            items = tuple(guidance.MissionItem(p) for p in ev.mission)
            out += [(ev.at_s, guidance.SetMission(items)), (ev.at_s, guidance.StartMission(0))]
        if ev.command is not None:
            out.append((ev.at_s, _command(dict(ev.command), tangent)))
    return out


def _command(c: dict[str, Any], tangent: LocalTangentFrame) -> object:
    name = c.pop("name")
    speed = c.get("speed_m_s")
    if name == "goto":
        if "to_m" in c:
            r = c["to_m"]
        else:
            r = tangent.enu_of_degrees(c["lat_deg"], c["lon_deg"], c["alt_m"])
        return guidance.Goto(tuple(r), speed)
    if name == "speed":
        return guidance.SetSpeed(speed)
    if name == "land":
        return guidance.Land()
    if name == "mission_start":
        return guidance.StartMission(0)
    return guidance.SetMode(name)  # hold, formation


def check(sc: Any, where: str, err: type[Exception]) -> None:
    """What can be known before the flight: each vehicle exists, each target is within
    [guidance] max_goto_m of the vehicle's start and above the ground."""
    if not any(ev.command or ev.mission or ev.param for ev in sc.events):
        return
    for n, ev in enumerate(sc.events):
        for v in targets(ev, sc.vehicles):
            if v > sc.vehicles:
                raise err(f"{where}: events[{n}] is for vehicle {v}, but the fleet has {sc.vehicles}")
    tangent = sc.tangent_frame()
    for v in range(1, sc.vehicles + 1):
        home = sc.initial_position(v)
        g = guidance.Guidance(v, sc.guidance, home)
        for at, cmd in commands_for(sc, v, tangent):
            targets_ = (
                [cmd.r]
                if isinstance(cmd, guidance.Goto)
                else ([i.r for i in cmd.items] if isinstance(cmd, guidance.SetMission) else [])
            )
            for r in targets_:
                try:
                    g._check_target(f"the event at {at:g} s for vehicle {v}", r)
                except guidance.CommandRefused as exc:
                    raise err(f"{where}: {exc}") from None
