"""The ground-station side of a controller node: telemetry out, a GCS's questions answered.

Streams HEARTBEAT, SYS_STATUS (the sensors the SIL stands in for: present, enabled,
healthy), HOME_POSITION (where the vehicle started) and EXTENDED_SYS_STATE (in the air, or
on the ground below 0.3 m) at 1 Hz, and ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT
and GPS_RAW_INT (a 3D fix of the true state) at `stream_hz` (simulated time), and answers what QGroundControl,
MAVProxy or MAVSDK ask: PARAM_REQUEST_LIST / PARAM_REQUEST_READ (the controller's gains
and limits, read-only: PARAM_SET is answered with the unchanged value), MISSION_REQUEST_LIST
(no mission: count 0), and commands.

Commands (COMMAND_LONG or COMMAND_INT) get exactly one COMMAND_ACK, addressed to the
sender, whose result is what was done:
- MAV_CMD_REQUEST_MESSAGE (param1 = message id): ACCEPTED and the message, for the streamed
  messages and AUTOPILOT_VERSION; TEMPORARILY_REJECTED before the first state; UNSUPPORTED
  for any other message;
- MAV_CMD_SET_MESSAGE_INTERVAL (param1 id, param2 interval us; 0 the default, -1 off) for
  a streamed message: ACCEPTED and the stream changed (an interval shorter than a control
  period streams every period); GET_MESSAGE_INTERVAL: ACCEPTED and MESSAGE_INTERVAL;
- MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: ACCEPTED and AUTOPILOT_VERSION, whose capability
  bits are only what the node does (MAVLink 2, float parameters, COMMAND_INT);
- a NaN or out-of-range parameter: DENIED; any other command: UNSUPPORTED.
A command repeated (a higher confirmation number) is answered again: each of these is
idempotent. Commands for another system or component are ignored.
"""

from __future__ import annotations

import math

from bridge.xplane import SimState
from controllers import mavlink_io
from controllers.mavlink_io import mavlink2

HEARTBEAT_HZ = 1.0
BASE_MODE = (mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
             | mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
CAPABILITIES = (mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT)
HEARTBEAT, SYS_STATUS = mavlink2.MAVLINK_MSG_ID_HEARTBEAT, mavlink2.MAVLINK_MSG_ID_SYS_STATUS
ATTITUDE, LOCAL_POSITION_NED = mavlink2.MAVLINK_MSG_ID_ATTITUDE, mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED
GLOBAL_POSITION_INT = mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
HOME_POSITION, EXTENDED_SYS_STATE = mavlink2.MAVLINK_MSG_ID_HOME_POSITION, mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
GPS_RAW_INT = mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT
STREAM_ORDER = (HEARTBEAT, SYS_STATUS, ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT, HOME_POSITION,
                EXTENDED_SYS_STATE, GPS_RAW_INT)
# The SIL hands the controller the true state, standing in for these sensors: all present,
# enabled and healthy (MAVSDK and QGroundControl read them as "position OK").
SENSORS = (mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink2.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | mavlink2.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink2.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | mavlink2.MAV_SYS_STATUS_SENSOR_GPS)
LANDED_BELOW_M = 0.3  # height above the ground under which EXTENDED_SYS_STATE says on the ground


_TYPES = {4: mavlink2.MAV_TYPE_QUADROTOR, 6: mavlink2.MAV_TYPE_HEXAROTOR, 8: mavlink2.MAV_TYPE_OCTOROTOR}


def vehicle_type(rotors: int) -> int:
    """HEARTBEAT's MAV_TYPE for a multirotor with that many rotors."""
    return _TYPES.get(rotors, mavlink2.MAV_TYPE_GENERIC)


class GroundStationLink:
    """Builds telemetry and replies for one vehicle; the node sends and logs the bytes."""

    def __init__(self, mav: mavlink2.MAVLink, params: dict[str, float], control_rate_hz: float,
                 stream_hz: float = 10.0, mav_type: int = mavlink2.MAV_TYPE_GENERIC):
        if not 0 < stream_hz <= control_rate_hz:
            raise ValueError(f"stream rate must be in (0, {control_rate_hz}] Hz, got {stream_hz}")
        for name in params:
            if len(name) > 16:
                raise ValueError(f"MAVLink parameter names have at most 16 characters: {name!r}")
        self.mav = mav
        self.mav_type = mav_type
        self.params = dict(params)
        self._names = list(self.params)
        self.rate = control_rate_hz
        hb, fast = max(1, int(round(control_rate_hz / HEARTBEAT_HZ))), max(1, int(round(control_rate_hz / stream_hz)))
        self.default_every = {HEARTBEAT: hb, SYS_STATUS: hb, ATTITUDE: fast, LOCAL_POSITION_NED: fast,
                              GLOBAL_POSITION_INT: fast, HOME_POSITION: hb, EXTENDED_SYS_STATE: hb, GPS_RAW_INT: fast}
        self.home: SimState | None = None  # the first state: where the vehicle started
        self.every = dict(self.default_every)  # frames between two of each streamed message; 0: off
        self._due = self._schedule()
        self.last: SimState | None = None  # the newest state, for messages asked for
        self.requests = 0

    def _schedule(self) -> list[tuple[int, int]]:
        return [(mid, self.every[mid]) for mid in STREAM_ORDER if self.every[mid]]

    def _message(self, mid: int, s: SimState) -> bytes:
        mav = self.mav
        if mid == HEARTBEAT:
            return mavlink_io.pack(mav, mav.heartbeat_encode(
                self.mav_type, mavlink2.MAV_AUTOPILOT_GENERIC, BASE_MODE, 0, mavlink2.MAV_STATE_ACTIVE))
        if mid == SYS_STATUS:
            return mavlink_io.pack(mav, mav.sys_status_encode(SENSORS, SENSORS, SENSORS, 0, 65535, -1, -1,
                                                              0, 0, 0, 0, 0, 0))
        if mid == ATTITUDE:
            return mavlink_io.encode_attitude(mav, s.t, s.euler_ned, s.w)
        if mid == LOCAL_POSITION_NED:
            return mavlink_io.encode_local_position(mav, s.t, s.r, s.v)
        if mid == GLOBAL_POSITION_INT:
            return mavlink_io.encode_global_position(mav, s.t, s.geodetic, s.v, s.euler_ned[2])
        if mid == HOME_POSITION:
            home = self.home or s
            return mavlink_io.encode_home(mav, home.geodetic, home.r)
        if mid == EXTENDED_SYS_STATE:
            landed = (mavlink2.MAV_LANDED_STATE_ON_GROUND if s.geodetic[2] < LANDED_BELOW_M
                      else mavlink2.MAV_LANDED_STATE_IN_AIR)
            return mavlink_io.pack(mav, mav.extended_sys_state_encode(mavlink2.MAV_VTOL_STATE_UNDEFINED, landed))
        return mavlink_io.encode_gps_raw(mav, s.t, s.geodetic, s.v)

    def telemetry(self, k: int, s: SimState) -> list[bytes]:
        """Messages due at control frame k (ATTITUDE etc. every few frames, HEARTBEAT at 1 Hz)."""
        self.last = s
        if self.home is None:
            self.home = s
        return [self._message(mid, s) for mid, every in self._due if k % every == 0]

    def handle(self, msg) -> list[bytes]:
        """Replies to one message from a ground station (an empty list if none is due)."""
        mav = self.mav
        kind = msg.get_type()
        target = getattr(msg, "target_system", 0)
        if target not in (0, mav.srcSystem):
            return []
        if kind in ("COMMAND_LONG", "COMMAND_INT") and msg.target_component not in (0, mav.srcComponent):
            return []
        self.requests += 1
        if kind == "PARAM_REQUEST_LIST":
            return [self._param(i) for i in range(len(self._names))]
        if kind == "PARAM_REQUEST_READ":
            name = _param_name(msg.param_id)
            if msg.param_index >= 0 and msg.param_index < len(self._names):
                return [self._param(msg.param_index)]
            if name in self.params:
                return [self._param(self._names.index(name))]
            return []
        if kind == "PARAM_SET":
            name = _param_name(msg.param_id)
            return [self._param(self._names.index(name))] if name in self.params else []  # read-only: echo
        if kind == "MISSION_REQUEST_LIST":
            return [mavlink_io.pack(mav, mav.mission_count_encode(msg.get_srcSystem(), msg.get_srcComponent(), 0,
                                                                  getattr(msg, "mission_type", 0)))]
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            result, extra = self._command(msg.command, msg.param1, msg.param2)
            ack = mavlink_io.pack(mav, mav.command_ack_encode(msg.command, result, 0, 0, msg.get_srcSystem(),
                                                              msg.get_srcComponent()))
            return [ack] + extra
        return []

    def _command(self, command: int, p1: float, p2: float) -> tuple[int, list[bytes]]:
        """(MAV_RESULT, the messages the command sends) of a command, carried out."""
        R = mavlink2
        if command in (R.MAV_CMD_REQUEST_MESSAGE, R.MAV_CMD_SET_MESSAGE_INTERVAL, R.MAV_CMD_GET_MESSAGE_INTERVAL):
            if not math.isfinite(p1) or p1 != int(p1) or p1 < 0:
                return R.MAV_RESULT_DENIED, []
            mid = int(p1)
            if command == R.MAV_CMD_REQUEST_MESSAGE:
                if mid == R.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                    return R.MAV_RESULT_ACCEPTED, [self._autopilot_version()]
                if mid not in self.every:
                    return R.MAV_RESULT_UNSUPPORTED, []
                if self.last is None:
                    return R.MAV_RESULT_TEMPORARILY_REJECTED, []
                return R.MAV_RESULT_ACCEPTED, [self._message(mid, self.last)]
            if mid not in self.every:
                return R.MAV_RESULT_UNSUPPORTED, []
            if command == R.MAV_CMD_GET_MESSAGE_INTERVAL:
                every = self.every[mid]
                us = int(round(every * 1e6 / self.rate)) if every else -1
                return R.MAV_RESULT_ACCEPTED, [mavlink_io.pack(self.mav, self.mav.message_interval_encode(mid, us))]
            if not math.isfinite(p2) or (p2 < 0 and p2 != -1):
                return R.MAV_RESULT_DENIED, []
            if p2 == -1:
                self.every[mid] = 0
            elif p2 == 0:
                self.every[mid] = self.default_every[mid]
            else:
                self.every[mid] = max(1, int(round(p2 * 1e-6 * self.rate)))
            self._due = self._schedule()
            return R.MAV_RESULT_ACCEPTED, []
        if command == R.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            if p1 != 1:
                return R.MAV_RESULT_DENIED, []
            return R.MAV_RESULT_ACCEPTED, [self._autopilot_version()]
        return R.MAV_RESULT_UNSUPPORTED, []

    def _autopilot_version(self) -> bytes:
        mav = self.mav
        return mavlink_io.pack(mav, mav.autopilot_version_encode(CAPABILITIES, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                                 0, 0, mav.srcSystem))

    def _param(self, index: int) -> bytes:
        name = self._names[index]
        return mavlink_io.pack(self.mav, self.mav.param_value_encode(
            name.encode("ascii"), float(self.params[name]), mavlink2.MAV_PARAM_TYPE_REAL32, len(self._names), index))


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]
