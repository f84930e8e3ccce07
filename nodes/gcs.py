"""The ground-station side of a controller node: telemetry out, a GCS's questions and commands answered.

Streams HEARTBEAT (the mode, PX4's encoding: nodes/gcs_modes.py), SYS_STATUS (the
sensors the SIL stands in for: present, enabled, healthy), HOME_POSITION (where the vehicle
started), EXTENDED_SYS_STATE (in the air, landing, or on the ground below 0.3 m) and, while
there is a mission, MISSION_CURRENT at 1 Hz; ATTITUDE, LOCAL_POSITION_NED,
GLOBAL_POSITION_INT and GPS_RAW_INT at `stream_hz` (simulated time). Without sensors (the
truth profile) these carry the true state and GPS_RAW_INT is a 3D fix of it; with sensors
ATTITUDE, LOCAL_POSITION_NED and GLOBAL_POSITION_INT carry the vehicle's estimate,
GPS_RAW_INT the GNSS model's newest fix (its fix type, HDOP/VDOP, accuracies, satellites
and noisy position; none with motion capture alone), and HIGHRES_IMU (the IMU,
magnetometer and barometer readings) and ESTIMATOR_STATUS (the filter's flags, test ratios
and accuracies) stream too. A change of mode sends a HEARTBEAT at once, with a STATUSTEXT; a mission item reached
sends MISSION_ITEM_REACHED.

Answers what QGroundControl, MAVProxy or MAVSDK ask and command:
- parameters (controllers/params.py): PARAM_REQUEST_LIST / _READ, and PARAM_SET, range-
  checked: a refused value is answered with the unchanged value and a STATUSTEXT saying why;
- the mission protocol (nodes/gcs_mission.py);
- offboard setpoints: SET_POSITION_TARGET_LOCAL_NED (frame LOCAL_NED) and
  SET_POSITION_TARGET_GLOBAL_INT, position and/or velocity (type_mask), yaw;
- commands (COMMAND_LONG or COMMAND_INT), each with exactly one COMMAND_ACK to the sender
  whose result is what was done: the steering commands (nodes/gcs_commands.py);
  REQUEST_MESSAGE (a streamed message, AUTOPILOT_VERSION or MISSION_CURRENT; TEMPORARILY_REJECTED
  before the first state); SET_MESSAGE_INTERVAL (param2 us; 0 the default, -1 off) and
  GET_MESSAGE_INTERVAL for a streamed message; REQUEST_AUTOPILOT_CAPABILITIES
  (AUTOPILOT_VERSION: MAVLink 2, float parameters, COMMAND_INT, MISSION_INT, and
  SET_POSITION_TARGET_LOCAL_NED / GLOBAL_INT). A NaN or out-of-range parameter is DENIED, any
  other command UNSUPPORTED; a refusal's reason goes to the sender as STATUSTEXT.
A steering command repeated with a higher confirmation number (the sender missed the ACK)
is answered with the first one's result and not carried out twice. Messages for another
system or component are ignored.
"""

from __future__ import annotations

import math

from bridge import frames, mavlink_io
from bridge.mavlink_io import mavlink2
from bridge.xplane import SimState
from controllers import guidance
from controllers.params import ParamRefused
from controllers.step import SetParam
from nodes import gcs_modes
from nodes.gcs_commands import STEERING, Steering
from nodes.gcs_mission import MissionServer
from nodes.gcs_protocol import MESSAGES_IN

M = mavlink2
HEARTBEAT_HZ = 1.0
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
)
HEARTBEAT, SYS_STATUS = M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_SYS_STATUS
ATTITUDE, LOCAL_POSITION_NED = M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
GLOBAL_POSITION_INT = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
HOME_POSITION, EXTENDED_SYS_STATE = M.MAVLINK_MSG_ID_HOME_POSITION, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
GPS_RAW_INT, MISSION_CURRENT = M.MAVLINK_MSG_ID_GPS_RAW_INT, M.MAVLINK_MSG_ID_MISSION_CURRENT
HIGHRES_IMU, ESTIMATOR_STATUS = M.MAVLINK_MSG_ID_HIGHRES_IMU, M.MAVLINK_MSG_ID_ESTIMATOR_STATUS
STREAM_ORDER = (
    HEARTBEAT,
    SYS_STATUS,
    ATTITUDE,
    LOCAL_POSITION_NED,
    GLOBAL_POSITION_INT,
    HOME_POSITION,
    EXTENDED_SYS_STATE,
    GPS_RAW_INT,
    MISSION_CURRENT,
    HIGHRES_IMU,
    ESTIMATOR_STATUS,
)
# The SIL hands the controller the true state, standing in for these sensors: all present,
# enabled and healthy (MAVSDK and QGroundControl read them as "position OK").
SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
)
# No geofence is present, and none is breached: its health bit says "no fault" (MAVProxy
# reads a clear bit as a breach).
HEALTHY = SENSORS | M.MAV_SYS_STATUS_GEOFENCE
LANDED_BELOW_M = guidance.Settings.landed_below_m  # height under which EXTENDED_SYS_STATE says on the ground
STATUSTEXT_CHARS = 50
NEVER_FRAMES = 1 << 40  # with no message streamed: frames until the schedule is looked at again
# SET_POSITION_TARGET_* type_mask: the bits that say "ignore" for position, velocity, yaw
IGNORE_POSITION, IGNORE_VELOCITY, IGNORE_YAW = 0b111, 0b111000, 1 << 10
SETPOINT_FRAMES_GLOBAL = (
    M.MAV_FRAME_GLOBAL_INT,
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
)


_TYPES = {4: M.MAV_TYPE_QUADROTOR, 6: M.MAV_TYPE_HEXAROTOR, 8: M.MAV_TYPE_OCTOROTOR}


def vehicle_type(rotors: int) -> int:
    """HEARTBEAT's MAV_TYPE for a multirotor with that many rotors."""
    return _TYPES.get(rotors, M.MAV_TYPE_GENERIC)


def statustext(mav: mavlink2.MAVLink, severity: int, text: str, chunk_id: int) -> list[bytes]:
    """STATUSTEXT packets of a text: one, or 50-character chunks sharing chunk_id (MAVLink 2)."""
    raw = text.encode("utf-8", "replace")
    if len(raw) <= STATUSTEXT_CHARS:
        return [mavlink_io.pack(mav, mav.statustext_encode(severity, raw))]
    parts = [raw[k : k + STATUSTEXT_CHARS] for k in range(0, len(raw), STATUSTEXT_CHARS)]
    return [mavlink_io.pack(mav, mav.statustext_encode(severity, part, chunk_id, n)) for n, part in enumerate(parts)]


class GroundStationLink:
    """Builds telemetry and replies for one vehicle's step; the node sends and logs the bytes."""

    def __init__(
        self,
        mav: mavlink2.MAVLink,
        step,
        tangent: frames.LocalTangentFrame,
        control_rate_hz: float,
        stream_hz: float = 10.0,
        mav_type: int = M.MAV_TYPE_GENERIC,
    ):
        if not 0 < stream_hz <= control_rate_hz:
            raise ValueError(f"stream rate must be in (0, {control_rate_hz}] Hz, got {stream_hz}")
        for name in step.params.names:
            if len(name) > 16:
                raise ValueError(f"MAVLink parameter names have at most 16 characters: {name!r}")
        self.mav, self.step, self.mav_type = mav, step, mav_type
        self.params = step.params
        self.rate = control_rate_hz
        self.missions = MissionServer(step, tangent, mav, self._pack)
        self.steering = Steering(step, tangent, self.missions)
        hb, fast = max(1, int(round(control_rate_hz / HEARTBEAT_HZ))), max(1, int(round(control_rate_hz / stream_hz)))
        self.default_every = {
            HEARTBEAT: hb,
            SYS_STATUS: hb,
            ATTITUDE: fast,
            LOCAL_POSITION_NED: fast,
            GLOBAL_POSITION_INT: fast,
            HOME_POSITION: hb,
            EXTENDED_SYS_STATE: hb,
            GPS_RAW_INT: fast,
            MISSION_CURRENT: hb,
            HIGHRES_IMU: 0,  # with sensors only (sensed())
            ESTIMATOR_STATUS: 0,
        }
        self._fast = fast
        self._readings = None  # with sensors: the newest readings (controllers.sensors.Readings)
        self._gnss = None  # the newest GNSS fix
        self._estimate = None  # the newest estimate (controllers.estimate.Estimate)
        self._baro_m = self._mag = None
        self.home: SimState | None = None  # the first state: where the vehicle started
        self.every = dict(self.default_every)  # frames between two of each streamed message; 0: off
        self._due = self._schedule()
        self.last: SimState | None = None  # the newest state, for messages asked for
        self.now = 0.0  # the flight time of the newest period, s: when commands take effect
        self.requests = 0
        self.refused = 0  # commands, setpoints and parameters refused
        self._last_steer: tuple | None = None  # (key, result, reason) of the last steering command
        self._chunk_id = 0
        self._setpoint_warned = -math.inf

    def _pack(self, msg) -> bytes:
        return mavlink_io.pack(self.mav, msg)

    def sensed(self, readings, estimate) -> None:
        """With sensors: this period's readings and estimate, for GPS_RAW_INT, HIGHRES_IMU and
        ESTIMATOR_STATUS (which stream from the first call)."""
        if self._readings is None:
            for mid in (HIGHRES_IMU, ESTIMATOR_STATUS):
                if self.every[mid] == 0 and self.default_every[mid] == 0:
                    self.every[mid] = self.default_every[mid] = self._fast
            self._due = self._schedule()
        self._readings, self._estimate = readings, estimate
        if readings.gnss is not None:
            self._gnss = readings.gnss
        if readings.baro is not None:
            self._baro_m = readings.baro.height_m
        if readings.mag is not None:
            self._mag = readings.mag.field_t

    def _schedule(self) -> list[tuple[int, int]]:
        # the frame telemetry() last went through the schedule at, and the first frame after it
        # at which a message is due (the frames between are skipped): the next telemetry()
        # goes through the new schedule
        self._looked, self._soonest = -1, 0
        return [(mid, self.every[mid]) for mid in STREAM_ORDER if self.every[mid]]

    def text(self, severity: int, text: str) -> list[bytes]:
        self._chunk_id = self._chunk_id % 65535 + 1
        return statustext(self.mav, severity, text, self._chunk_id)

    def _message(self, mid: int, s: SimState) -> bytes | None:
        mav, g = self.mav, self.step.guidance
        if mid == HEARTBEAT:
            return self._pack(
                mav.heartbeat_encode(
                    self.mav_type,
                    gcs_modes.AUTOPILOT,
                    gcs_modes.base_mode(g.mode, g.armed),
                    gcs_modes.custom_mode(g.mode),
                    M.MAV_STATE_ACTIVE if g.armed else M.MAV_STATE_STANDBY,
                )
            )
        if mid == SYS_STATUS:
            return self._pack(mav.sys_status_encode(SENSORS, SENSORS, HEALTHY, 0, 65535, -1, -1, 0, 0, 0, 0, 0, 0))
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
            if s.geodetic[2] < LANDED_BELOW_M or not g.armed:
                landed = M.MAV_LANDED_STATE_ON_GROUND
            else:
                landed = M.MAV_LANDED_STATE_LANDING if g.mode == "land" else M.MAV_LANDED_STATE_IN_AIR
            return self._pack(mav.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, landed))
        if mid == MISSION_CURRENT:
            return self.missions.current_message() if g.mission or self.missions.items else None
        if mid == HIGHRES_IMU:
            return self._highres_imu(s.t)
        if mid == ESTIMATOR_STATUS:
            e = self._estimate
            return None if e is None else mavlink_io.encode_estimator_status(mav, s.t, e.health)
        if self._readings is not None:
            fix = self._gnss
            if fix is None:
                return None  # no receiver (motion capture), or none yet
            geo = self.steering.tangent.to_geodetic(fix.r) if fix.fix_type >= 3 else None
            return mavlink_io.encode_gps_fix(mav, fix.t_valid, fix, geo)
        return mavlink_io.encode_gps_raw(mav, s.t, s.geodetic, s.v)

    def _highres_imu(self, t: float) -> bytes | None:
        rd = self._readings
        if rd is None or rd.imu is None:
            return None
        return mavlink_io.encode_highres_imu(self.mav, t, rd.imu.f, rd.imu.w, self._mag, self._baro_m)

    def telemetry(self, k: int, s: SimState, t: float | None = None) -> list[bytes]:
        """Messages due at control frame k (ATTITUDE etc. every few frames, HEARTBEAT at 1 Hz),
        after what the vehicle has to tell (a new mode, a mission item reached)."""
        self.last = s
        self.now = s.t if t is None else t
        if self.home is None:
            self.home = s
        out = self._notices(s) if self.step.guidance.notices else []
        if self._looked < k < self._soonest:  # no message is due at k: the schedule is not gone through
            return out
        for mid, every in self._due:
            if k % every == 0:
                packet = self._message(mid, s)
                if packet is not None:
                    out.append(packet)
        self._looked = k
        self._soonest = min([(k // every + 1) * every for _, every in self._due], default=k + NEVER_FRAMES)
        return out

    def observe(self, s: SimState, t: float | None = None) -> None:
        """What telemetry() keeps of period s (the newest state, the time, home), without making
        the messages: for a node whose telemetry nobody receives. Its notices are dropped."""
        self.last = s
        self.now = s.t if t is None else t
        if self.home is None:
            self.home = s
        if self.step.guidance.notices:
            self.step.guidance.notices = []

    def _notices(self, s: SimState) -> list[bytes]:
        out = []
        notices, self.step.guidance.notices = self.step.guidance.notices, []
        for n in notices:
            if n.kind == "mode":
                heartbeat = self._message(HEARTBEAT, s)
                if heartbeat is not None:
                    out.append(heartbeat)
                out += self.text(M.MAV_SEVERITY_INFO, f"V{self.step.i} mode {n.value}")
            elif n.kind == "current":
                out.append(self.missions.current_message())
            elif n.kind == "reached":
                out.append(self.missions.reached_message(n.value))
            else:
                out += self.text(n.severity, str(n.value))
        return out

    # --- requests and commands -------------------------------------------------------------
    def handle(self, msg) -> list[bytes]:
        """Replies to one message from a ground station (an empty list if none is due)."""
        kind = msg.get_type()
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.mav.srcSystem):
            return []
        if getattr(msg, "target_component", 0) not in (0, self.mav.srcComponent):
            return []
        self.requests += 1
        if kind not in MESSAGES_IN:  # the one list of what a vehicle takes (nodes/gcs_protocol.py)
            return []
        if kind.startswith("PARAM_"):
            return self._param_message(kind, msg)
        if kind.startswith("MISSION_"):
            replies = self.missions.handle(self.now, msg)
            if self.missions.status:
                self.refused += 1
                replies += self.text(M.MAV_SEVERITY_WARNING, self.missions.status)
            return replies
        if kind in ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"):
            return self._setpoint(kind, msg)
        if kind == "SET_MODE":
            result, reason = self.steering.set_mode(self.now, msg.base_mode, msg.custom_mode)
            return self._ack(msg, M.MAVLINK_MSG_ID_SET_MODE, result, reason)
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            if msg.command in STEERING:
                return self._steer(msg)
            result, extra = self._command(msg.command, msg.param1, msg.param2)
            return self._ack(msg, msg.command, result, None) + extra
        return []

    def _ack(self, msg, command: int, result: int, reason: str | None) -> list[bytes]:
        ack = self._pack(
            self.mav.command_ack_encode(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        )
        if reason is None:
            return [ack]
        self.refused += 1
        return [ack] + self.text(M.MAV_SEVERITY_WARNING, reason)

    def _steer(self, msg) -> list[bytes]:
        key = (
            msg.get_srcSystem(),
            msg.get_srcComponent(),
            msg.command,
            msg.param1,
            msg.param2,
            msg.param3,
            msg.param4,
            getattr(msg, "param5", getattr(msg, "x", 0)),
            getattr(msg, "param6", getattr(msg, "y", 0)),
            getattr(msg, "param7", getattr(msg, "z", 0)),
        )
        if getattr(msg, "confirmation", 0) > 0 and self._last_steer and self._last_steer[0] == key:
            _, result, reason = self._last_steer  # a retransmission: the ACK was lost, the command was done
            return self._ack(msg, msg.command, result, reason)
        result, reason = self.steering.run(self.now, msg)
        self._last_steer = (key, result, reason)
        return self._ack(msg, msg.command, result, reason)

    def _setpoint(self, kind: str, msg) -> list[bytes]:
        mask = msg.type_mask
        try:
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                if msg.coordinate_frame != M.MAV_FRAME_LOCAL_NED:
                    raise guidance.CommandRefused(
                        f"offboard setpoints in frame {msg.coordinate_frame}: only LOCAL_NED (1) is supported"
                    )
                r = None if mask & IGNORE_POSITION else frames.ned_to_enu((msg.x, msg.y, msg.z))
            else:
                if msg.coordinate_frame not in SETPOINT_FRAMES_GLOBAL:
                    raise guidance.CommandRefused(
                        f"offboard setpoints in frame {msg.coordinate_frame}: only the "
                        "GLOBAL_*_INT frames are supported"
                    )
                r = (
                    None
                    if mask & IGNORE_POSITION
                    else self.steering.tangent.enu_of_degrees(
                        mavlink_io.from_deg_e7(msg.lat_int), mavlink_io.from_deg_e7(msg.lon_int), msg.alt
                    )
                )
            v = None if mask & IGNORE_VELOCITY else frames.ned_to_enu((msg.vx, msg.vy, msg.vz))
            yaw = None if mask & IGNORE_YAW or math.isnan(msg.yaw) else frames.yaw_enu_from_heading_ned(msg.yaw)
            self.step.command(self.now, guidance.Setpoint(r, v, yaw))
        except guidance.CommandRefused as exc:
            self.refused += 1
            if self.now - self._setpoint_warned >= 1.0:  # a stream of bad setpoints: one warning a second
                self._setpoint_warned = self.now
                return self.text(M.MAV_SEVERITY_WARNING, str(exc))
        return []

    def _param_message(self, kind: str, msg) -> list[bytes]:
        names = self.params.names
        if kind == "PARAM_REQUEST_LIST":
            return [self._param(i) for i in range(len(names))]
        if kind == "PARAM_REQUEST_READ":
            name = _param_name(msg.param_id)
            if 0 <= msg.param_index < len(names):
                return [self._param(msg.param_index)]
            return [self._param(names.index(name))] if name in names else []
        if kind == "PARAM_SET":
            name = _param_name(msg.param_id)
            if name not in names:
                self.refused += 1
                return self.text(M.MAV_SEVERITY_WARNING, f"V{self.step.i} has no parameter {name}")
            try:
                self.step.command(self.now, SetParam(name, msg.param_value))
            except ParamRefused as exc:  # answered with the value still in force
                self.refused += 1
                return [self._param(names.index(name))] + self.text(M.MAV_SEVERITY_WARNING, str(exc))
            return [self._param(names.index(name))]
        return []

    def _command(self, command: int, p1: float, p2: float) -> tuple[int, list[bytes]]:
        """(MAV_RESULT, the messages the command sends) of a message-stream command, carried out."""
        if command in (M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAV_CMD_GET_MESSAGE_INTERVAL):
            if not math.isfinite(p1) or p1 != int(p1) or p1 < 0:
                return M.MAV_RESULT_DENIED, []
            mid = int(p1)
            if command == M.MAV_CMD_REQUEST_MESSAGE:
                if mid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                    return M.MAV_RESULT_ACCEPTED, [self._autopilot_version()]
                if mid not in self.every:
                    return M.MAV_RESULT_UNSUPPORTED, []
                if mid == MISSION_CURRENT:
                    return M.MAV_RESULT_ACCEPTED, [self.missions.current_message()]
                packet = self._message(mid, self.last) if self.last is not None else None
                if packet is None:  # no state yet to tell
                    return M.MAV_RESULT_TEMPORARILY_REJECTED, []
                return M.MAV_RESULT_ACCEPTED, [packet]
            if mid not in self.every:
                return M.MAV_RESULT_UNSUPPORTED, []
            if command == M.MAV_CMD_GET_MESSAGE_INTERVAL:
                every = self.every[mid]
                us = int(round(every * 1e6 / self.rate)) if every else -1
                return M.MAV_RESULT_ACCEPTED, [self._pack(self.mav.message_interval_encode(mid, us))]
            if not math.isfinite(p2) or (p2 < 0 and p2 != -1):
                return M.MAV_RESULT_DENIED, []
            if p2 == -1:
                self.every[mid] = 0
            elif p2 == 0:
                self.every[mid] = self.default_every[mid]
            else:
                self.every[mid] = max(1, int(round(p2 * 1e-6 * self.rate)))
            self._due = self._schedule()
            return M.MAV_RESULT_ACCEPTED, []
        if command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            if p1 != 1:
                return M.MAV_RESULT_DENIED, []
            return M.MAV_RESULT_ACCEPTED, [self._autopilot_version()]
        return M.MAV_RESULT_UNSUPPORTED, []

    def _autopilot_version(self) -> bytes:
        mav = self.mav
        return self._pack(
            mav.autopilot_version_encode(CAPABILITIES, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, mav.srcSystem)
        )

    def _param(self, index: int) -> bytes:
        name = self.params.names[index]
        return self._pack(
            self.mav.param_value_encode(
                name.encode("ascii"), self.params.value(name), M.MAV_PARAM_TYPE_REAL32, len(self.params.names), index
            )
        )


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]
