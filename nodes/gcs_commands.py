"""Commands that steer a vehicle, from MAVLink to the per-vehicle step's records.

Each returns the MAV_RESULT of what was done, and the reason when it was not:
- DO_SET_MODE (PX4's numbers, nodes/gcs_modes.py) and SET_MODE: the mode;
- DO_REPOSITION (lat, lon in deg or degE7, alt in m above the ground, yaw in deg from
  north; NaN keeps the current value; param1 a speed in m/s, -1 keeps it): goto. A follower
  leaves the formation; the leader's followers keep theirs;
- DO_CHANGE_SPEED (param1 0 airspeed or 1 ground speed, both the horizontal speed; param2
  m/s, -1 no change, -2 the default): the leader's path speed in formation (the default:
  the scenario's path speed), otherwise the goto and mission speed (the default:
  [guidance] cruise_m_s);
- NAV_LOITER_UNLIM, DO_PAUSE_CONTINUE (param1 0): hold; DO_PAUSE_CONTINUE 1: the mission;
- NAV_LAND (where the vehicle is): land; then it disarms on the ground;
- MISSION_START (param1 the first item): the mission;
- COMPONENT_ARM_DISARM: arm on the ground, disarm on the ground only.
A command the step refuses (controllers/guidance.py says why) is DENIED; the reason goes
out as a STATUSTEXT.
"""

from __future__ import annotations

import math

from bridge import frames, mavlink_io
from bridge.mavlink_io import mavlink2 as M
from controllers import guidance
from controllers.params import ParamRefused
from nodes import gcs_modes

GLOBAL_FRAMES = (
    M.MAV_FRAME_GLOBAL,
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    M.MAV_FRAME_GLOBAL_INT,
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
)
INT32_MAX = 2**31 - 1

STEERING = {
    M.MAV_CMD_DO_SET_MODE,
    M.MAV_CMD_DO_REPOSITION,
    M.MAV_CMD_DO_CHANGE_SPEED,
    M.MAV_CMD_NAV_LOITER_UNLIM,
    M.MAV_CMD_DO_PAUSE_CONTINUE,
    M.MAV_CMD_NAV_LAND,
    M.MAV_CMD_MISSION_START,
    M.MAV_CMD_COMPONENT_ARM_DISARM,
}


class Refused(Exception):
    """(MAV_RESULT, reason)."""

    def __init__(self, result: int, reason: str):
        super().__init__(reason)
        self.result = result


def global_to_enu(tangent: frames.LocalTangentFrame, lat_deg: float, lon_deg: float, alt_m: float):
    """A global position (deg, m above the ground; the ground of the simulated planet is at
    0 m, so AMSL and relative altitudes agree) -> m ENU in the scenario's frame."""
    return tangent.enu_of_degrees(lat_deg, lon_deg, alt_m)


class Steering:
    """The steering commands of one vehicle; `now` is the flight time they happen at."""

    def __init__(self, step, tangent: frames.LocalTangentFrame, missions):
        self.step, self.tangent, self.missions = step, tangent, missions

    def run(self, t: float, msg) -> tuple[int, str | None]:
        """(MAV_RESULT, reason or None) of a COMMAND_LONG / COMMAND_INT in STEERING."""
        try:
            cmd = self._record(t, msg)
            if cmd is not None:  # None: a command that asks for no change
                self.step.command(t, cmd)
        except Refused as exc:
            return exc.result, str(exc)
        except (guidance.CommandRefused, ParamRefused) as exc:
            return M.MAV_RESULT_DENIED, str(exc)
        return M.MAV_RESULT_ACCEPTED, None

    def set_mode(self, t: float, base: int, custom: int) -> tuple[int, str | None]:
        """SET_MODE (message 11): the mode of PX4's custom_mode."""
        mode = gcs_modes.from_set_mode(base, (custom >> 16) & 0xFF, (custom >> 24) & 0xFF)
        if mode is None:
            return M.MAV_RESULT_DENIED, _no_mode(custom)
        try:
            self.step.command(t, self._mode(mode))
        except guidance.CommandRefused as exc:
            return M.MAV_RESULT_DENIED, str(exc)
        return M.MAV_RESULT_ACCEPTED, None

    def _mode(self, mode: str):
        if mode == "mission":
            return guidance.StartMission(self.step.guidance.current if self.step.guidance.mission else 0)
        return guidance.SetMode(mode)

    def _record(self, t: float, msg):
        c, p = msg.command, (msg.param1, msg.param2, msg.param3, msg.param4)
        if c == M.MAV_CMD_DO_SET_MODE:
            _finite(p[:3])
            mode = gcs_modes.from_set_mode(*p[:3])
            if mode is None:
                raise Refused(M.MAV_RESULT_DENIED, _no_mode(int(p[1]) << 16 | int(p[2]) << 24))
            return self._mode(mode)
        if c == M.MAV_CMD_DO_REPOSITION:
            return self._reposition(msg)
        if c == M.MAV_CMD_DO_CHANGE_SPEED:
            _finite(p[:2])
            if p[0] not in (0.0, 1.0):
                raise Refused(
                    M.MAV_RESULT_DENIED,
                    f"DO_CHANGE_SPEED param1 (speed type) {p[0]:g}: only 0 "
                    "(airspeed) and 1 (ground speed) set the horizontal speed",
                )
            if p[1] == -1:  # MAVLink's "no change": nothing to do, and so done
                return None
            return guidance.SetSpeed(None if p[1] == -2 else p[1])
        if c == M.MAV_CMD_NAV_LOITER_UNLIM or (c == M.MAV_CMD_DO_PAUSE_CONTINUE and p[0] == 0):
            return guidance.SetMode("hold")
        if c == M.MAV_CMD_DO_PAUSE_CONTINUE:
            if p[0] != 1:
                raise Refused(M.MAV_RESULT_DENIED, f"DO_PAUSE_CONTINUE param1 is 0 (pause) or 1 (continue), not {p[0]}")
            return self._mode("mission")
        if c == M.MAV_CMD_NAV_LAND:
            x, y = _position(msg)
            if x is not None or y is not None:
                raise Refused(
                    M.MAV_RESULT_DENIED, "NAV_LAND lands where the vehicle is: leave latitude and longitude NaN (or 0)"
                )
            return guidance.Land()
        if c == M.MAV_CMD_MISSION_START:
            _finite(p[:1])
            index = self.missions.index_of(int(p[0])) if p[0] > 0 else 0
            if index is None:
                raise Refused(M.MAV_RESULT_DENIED, f"the mission has no waypoint at item {int(p[0])}")
            return guidance.StartMission(index)
        if c == M.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] not in (0.0, 1.0):
                raise Refused(M.MAV_RESULT_DENIED, f"COMPONENT_ARM_DISARM param1 is 1 (arm) or 0 (disarm), not {p[0]}")
            return guidance.Arm(p[0] == 1.0)
        raise Refused(M.MAV_RESULT_UNSUPPORTED, f"command {c} is not supported")

    def _reposition(self, msg):
        p1, p4 = msg.param1, msg.param4
        frame = getattr(msg, "frame", M.MAV_FRAME_GLOBAL)
        if frame not in GLOBAL_FRAMES:
            raise Refused(M.MAV_RESULT_DENIED, f"DO_REPOSITION in frame {frame}: only global frames are supported")
        if math.isnan(p1):  # MAVSDK leaves the speed NaN: the default
            p1 = -1.0
        _finite((p1,))
        if p1 != -1 and not p1 > 0:
            raise Refused(M.MAV_RESULT_DENIED, f"DO_REPOSITION speed must be -1 (keep) or > 0 m/s, got {p1}")
        last = self.step.guidance.last
        here = last.r if last is not None else self.step.guidance.home
        here_lat, here_lon, here_alt = self.tangent.degrees_of_enu(here)
        lat, lon = _position(msg)
        alt = msg.z if hasattr(msg, "z") else msg.param7
        lat = here_lat if lat is None else lat
        lon = here_lon if lon is None else lon
        alt = here_alt if math.isnan(alt) else alt
        _finite((lat, lon, alt))
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            raise Refused(M.MAV_RESULT_DENIED, f"DO_REPOSITION to latitude {lat}, longitude {lon}: out of range")
        r = global_to_enu(self.tangent, lat, lon, alt)
        yaw = None if math.isnan(p4) else frames.yaw_enu_from_heading_deg(p4)
        return guidance.Goto(r, None if p1 == -1 else p1, yaw)


def _position(msg) -> tuple[float | None, float | None]:
    """(lat, lon) in degrees of a command's param5/6 (COMMAND_LONG) or x/y (COMMAND_INT,
    degE7); None where the command leaves it to the vehicle (NaN, 0 or INT32_MAX)."""
    if hasattr(msg, "x"):
        vals = [None if v in (0, INT32_MAX) else mavlink_io.from_deg_e7(v) for v in (msg.x, msg.y)]
    else:
        vals = [None if (math.isnan(v) or v == 0.0) else v for v in (msg.param5, msg.param6)]
    return vals[0], vals[1]


def _finite(values) -> None:
    for v in values:
        if not math.isfinite(v):
            raise Refused(M.MAV_RESULT_DENIED, "a parameter the command needs is NaN or infinite")


def _no_mode(custom: int) -> str:
    return f"custom mode {(custom >> 16) & 0xFF}/{(custom >> 24) & 0xFF} is none of this vehicle's: " + ", ".join(
        f"{m} ({a}/{b})" for m, (a, b) in gcs_modes.PX4.items()
    )
