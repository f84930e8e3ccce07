"""The ground-station side of a controller node: telemetry out, a GCS's questions answered.

Streams HEARTBEAT and SYS_STATUS at 1 Hz, ATTITUDE, LOCAL_POSITION_NED and
GLOBAL_POSITION_INT at `stream_hz` (simulated time), and answers what QGroundControl or
MAVProxy asks on connect: PARAM_REQUEST_LIST / PARAM_REQUEST_READ (the controller's gains
and limits, read-only), MISSION_REQUEST_LIST (no mission: count 0), COMMAND_LONG (ACK).
"""

from __future__ import annotations

from bridge.xplane import SimState
from controllers import mavlink_io
from controllers.mavlink_io import mavlink2

HEARTBEAT_HZ = 1.0
BASE_MODE = (mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
             | mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
ACCEPTED_COMMANDS = {mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mavlink2.MAV_CMD_REQUEST_MESSAGE,
                     mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL}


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
        self._every = max(1, int(round(control_rate_hz / stream_hz)))
        self._hb_every = max(1, int(round(control_rate_hz / HEARTBEAT_HZ)))
        self.requests = 0

    def telemetry(self, k: int, s: SimState) -> list[bytes]:
        """Messages due at control frame k (ATTITUDE etc. every few frames, HEARTBEAT at 1 Hz)."""
        out = []
        mav = self.mav
        if k % self._hb_every == 0:
            out.append(mavlink_io.pack(mav, mav.heartbeat_encode(
                self.mav_type, mavlink2.MAV_AUTOPILOT_GENERIC, BASE_MODE, 0, mavlink2.MAV_STATE_ACTIVE)))
            out.append(mavlink_io.pack(mav, mav.sys_status_encode(0, 0, 0, 0, 65535, -1, -1, 0, 0, 0, 0, 0, 0)))
        if k % self._every == 0:
            out.append(mavlink_io.encode_attitude(mav, s.t, s.euler_ned, s.w))
            out.append(mavlink_io.encode_local_position(mav, s.t, s.r, s.v))
            out.append(mavlink_io.encode_global_position(mav, s.t, s.geodetic, s.v, s.euler_ned[2]))
        return out

    def handle(self, msg) -> list[bytes]:
        """Replies to one message from a ground station (an empty list if none is due)."""
        mav = self.mav
        kind = msg.get_type()
        target = getattr(msg, "target_system", 0)
        if target not in (0, mav.srcSystem):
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
        if kind == "COMMAND_LONG":
            result = (mavlink2.MAV_RESULT_ACCEPTED if msg.command in ACCEPTED_COMMANDS
                      else mavlink2.MAV_RESULT_UNSUPPORTED)
            return [mavlink_io.pack(mav, mav.command_ack_encode(msg.command, result))]
        return []

    def _param(self, index: int) -> bytes:
        name = self._names[index]
        return mavlink_io.pack(self.mav, self.mav.param_value_encode(
            name.encode("ascii"), float(self.params[name]), mavlink2.MAV_PARAM_TYPE_REAL32, len(self._names), index))


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]
