"""X-Plane's UDP wire format: the one module that knows its bytes, units and axes.

DATA packets: b"DATA" + one byte (X-Plane's "internal use" byte; any value accepted), then
records of a little-endian int32 index and 8 float32 values (36 bytes each). -999 means
"no value" in a slot. Records used here (X-Plane 11 Data Output numbering):

  1  times:        real s, total s, mission s, timer s, -, zulu h, local h, hobbs h
  16 ang. vel.:    Q, P, R rad/s (pitch, roll, yaw rates, body FRD)
  17 attitude:     pitch deg, roll deg, true heading deg, magnetic heading deg
  20 lat/lon/alt:  lat deg, lon deg, alt ft MSL, alt ft AGL, on runway, alt ind ft, -, -
  21 loc/vel:      x, y, z m (OpenGL: x east, y up, z south), vX, vY, vZ m/s, dist ft, dist nm
  25 throttle cmd: throttle 1..8, ratio 0..1
  26 throttle act: throttle 1..8, ratio 0..1

With sensors on ([sensors] profile other than truth), the sim node's state packet also
carries that period's sensor readings, after the state's records: X-Plane's own record 4
for the accelerometer, and this project's extension records (indices X-Plane does not
use) for the rest. A record is present only when its sensor has a new reading.

  4   g-load:      -, -, -, -, normal g, axial g, side g, -   (accelerometer: specific force
                   / g0 in body axes: normal = up (-z FRD), axial = forward (x), side = right (y))
  240 gyro:        p, q, r rad/s (body FRD)
  241 GNSS:        east, north, up m; v east, north, up m/s; fix type; age s (latency)
  242 GNSS info:   eph m, epv m, satellites, HDOP, VDOP, velocity sigma m/s
  243 barometer:   height m above the origin
  244 magnetometer: x, y, z T (body FRD)
  245 motion capture: east, north, up m; qw, qx, qy, qz (body FLU into ENU); age s

A record has THROTTLE_SLOTS = 8 throttle slots whatever the airframe: a vehicle with fewer
rotors fills its own and sends the rest as 0, which the sim node ignores.

Frame counter (this project's lockstep extension, still valid X-Plane): a throttle frame
carries record 1 with "total time" = the simulated time of the state the throttles were
computed from; the frame index is round(t * control rate). float32 resolves it exactly
for more than 25 hours of flight at 90 Hz.

RREF (subscribe): b"RREF" + byte + int32 freq + int32 index + char[400] name (413 bytes);
replies b"RREF," + (int32 index, float32 value) pairs to the subscriber's address; freq 0
unsubscribes. DREF (set): b"DREF" + byte + float32 value + char[500] name (509 bytes), the
name cut at its first NUL, trailing spaces stripped, "[n]" parsed as an array index.
"""

from __future__ import annotations

import math
import re
import struct
from math import isfinite
from typing import NamedTuple

from bridge import frames, units
from bridge.compiled import wire as _compiled  # the hot paths in compiled code, or None: Python's alone
from bridge.frames import Vec3

NO_VALUE = -999.0
THROTTLE_SLOTS = 8  # values in a DATA record, so throttles in record 25 or 26
RECORD = struct.Struct("<i%df" % THROTTLE_SLOTS)
HEADER_LEN = 5
RREF_LEN = 413
DREF_LEN = 509
_RREF_HEAD = struct.Struct("<ii")
_PAIR = struct.Struct("<if")

REC_TIMES, REC_RATES, REC_ATTITUDE, REC_GEO, REC_LOCAL, REC_THROTTLE_CMD, REC_THROTTLE_ACT = 1, 16, 17, 20, 21, 25, 26
KNOWN_RECORDS = frozenset((REC_TIMES, REC_RATES, REC_ATTITUDE, REC_GEO, REC_LOCAL, REC_THROTTLE_CMD, REC_THROTTLE_ACT))
REC_GLOAD, REC_GYRO, REC_GNSS, REC_GNSS_INFO, REC_BARO, REC_MAG, REC_MOCAP = 4, 240, 241, 242, 243, 244, 245
SENSOR_RECORDS = frozenset((REC_GLOAD, REC_GYRO, REC_GNSS, REC_GNSS_INFO, REC_BARO, REC_MAG, REC_MOCAP))


def enu_to_xplane_local(v: Vec3) -> Vec3:
    """(east, north, up) -> X-Plane's local OpenGL axes (x east, y up, z south)."""
    return (v[0], v[2], -v[1])


def xplane_local_to_enu(v: Vec3) -> Vec3:
    """X-Plane's local OpenGL axes (x east, y up, z south) -> (east, north, up)."""
    return (v[0], -v[2], v[1])


class XPlaneDecodeError(ValueError):
    """A datagram that is not valid X-Plane UDP; `kind` names the fault for counting."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def packet_kind(buf: bytes) -> str:
    """'DATA', 'RREF', 'DREF' or '' for anything else (by the 4-byte header)."""
    head = bytes(buf[:4])
    return head.decode("ascii") if head in (b"DATA", b"RREF", b"DREF") else ""


# --- DATA ---------------------------------------------------------------------------


def encode_data(records: dict[int, tuple[float, ...]]) -> bytes:
    """DATA packet from {index: 8 values}; shorter value tuples are padded with -999."""
    parts = [b"DATA\x00"]
    for index, values in records.items():
        vals = tuple(values) + (NO_VALUE,) * (8 - len(values))
        parts.append(RECORD.pack(index, *vals))
    return b"".join(parts)


def decode_data(buf: bytes) -> dict[int, tuple[float, ...]]:
    """{index: 8 values} from a DATA packet; raises XPlaneDecodeError on a malformed one."""
    if bytes(buf[:4]) != b"DATA":
        raise XPlaneDecodeError("not_data", "not a DATA packet")
    body = len(buf) - HEADER_LEN
    if body <= 0 or body % RECORD.size:
        raise XPlaneDecodeError("data_length", f"DATA packet of {len(buf)} bytes is not 5 + 36 n")
    out = {}
    for off in range(HEADER_LEN, len(buf), RECORD.size):
        index, *vals = RECORD.unpack_from(buf, off)
        out[index] = tuple(vals)
    return out


# --- the simulator's state ------------------------------------------------------------


class SimState(NamedTuple):
    """A vehicle's state as decoded from the sim node's DATA packet (paper frames, SI).

    Built every control period: a NamedTuple is as immutable as a frozen dataclass and
    half as costly to build."""

    t: float  # simulated time, s
    r: Vec3  # m, ENU
    v: Vec3  # m/s, ENU
    euler_ned: Vec3  # roll, pitch, heading, rad
    w: Vec3  # body rates, rad/s, FLU
    geodetic: Vec3  # lat rad, lon rad, height m
    throttles: tuple[float, ...]  # actual motor throttles
    sensors: dict[int, tuple[float, ...]] | None = None  # the sensor records (SENSOR_RECORDS) it carried

    @property
    def R(self) -> frames.Mat3:
        return frames.attitude_enu_from_euler_ned(*self.euler_ned)


def encode_state(
    t: float,
    real_time_s: float,
    r: Vec3,
    v: Vec3,
    euler_ned: Vec3,
    w_flu: Vec3,
    geodetic: Vec3,
    throttles: tuple[float, ...],
    ground_height_m: float = 0.0,
) -> bytes:
    """The sim node's state packet, in X-Plane's units and axes."""
    roll, pitch, heading = euler_ned
    p, q, rr = frames.flu_to_frd(w_flu)
    x, y, z = enu_to_xplane_local(r)
    vx, vy, vz = enu_to_xplane_local(v)
    lat, lon, h = geodetic
    alt_msl_ft = units.m_to_ft(h + ground_height_m)
    hd = math.degrees(heading) % 360.0
    return encode_data(
        {
            REC_TIMES: (real_time_s, t, t, t, NO_VALUE, NO_VALUE, NO_VALUE, NO_VALUE),
            REC_RATES: (q, p, rr, NO_VALUE, NO_VALUE, NO_VALUE, NO_VALUE, NO_VALUE),
            REC_ATTITUDE: (math.degrees(pitch), math.degrees(roll), hd, hd, NO_VALUE, NO_VALUE, NO_VALUE, NO_VALUE),
            REC_GEO: (
                math.degrees(lat),
                math.degrees(lon),
                alt_msl_ft,
                units.m_to_ft(h),
                0.0,
                alt_msl_ft,
                NO_VALUE,
                NO_VALUE,
            ),
            REC_LOCAL: (x, y, z, vx, vy, vz, NO_VALUE, NO_VALUE),
            REC_THROTTLE_ACT: slots(throttles),
        }
    )


_STATE_RECORDS = (REC_TIMES, REC_RATES, REC_ATTITUDE, REC_GEO, REC_LOCAL)
_NV = NO_VALUE
STATE_LAYOUT = (REC_TIMES, REC_RATES, REC_ATTITUDE, REC_GEO, REC_LOCAL, REC_THROTTLE_ACT)  # the sim node's
_STATE_STRUCT = struct.Struct("<5x" + "i8f" * len(STATE_LAYOUT))  # the sim node's own packet, in order
_STATE_SIZE = _STATE_STRUCT.size  # 221 bytes
# What decode_state reads of that packet: each record's index, the first six values of
# records 1, 16, 17, 20 and 21 (the ones it checks) and the eight throttles; the two
# unused slots of those five records are skipped (8x), so the checked values and the four
# record indices between them (finite ints) are one run, v[1:35]
_STATE_READ = struct.Struct("<5x" + "i6f8x" * (len(STATE_LAYOUT) - 1) + "i8f")
_STATE_READ_LAYOUT = slice(0, 36, 7)  # where the record indices are in what _STATE_READ gives
_M_PER_FT = units.M_PER_FT
_tuple_new = tuple.__new__  # a NamedTuple from its fields' tuple, without its Python-level __new__
_STATE_PACK = struct.Struct("<5s" + "i8f" * len(STATE_LAYOUT))  # with the DATA header
_D2R = units.RAD_PER_DEG
_R2D = units.DEG_PER_RAD


def encode_state_flat(
    t: float,
    real_time_s: float,
    r: Vec3,
    v: Vec3,
    euler_ned: Vec3,
    w_flu: Vec3,
    geodetic: Vec3,
    throttles: tuple[float, ...],
    ground_height_m: float = 0.0,
) -> bytes:
    """encode_state's packet, packed in one go (the sim node's hot path): bridge/_wire.c's
    when it is built and takes these arguments (tuples of floats, eight throttles), else
    _encode_state_flat's; the same bytes (a test holds them equal)."""
    if _compiled is not None:
        packet = _wire_encode_state(t, real_time_s, r, v, euler_ned, w_flu, geodetic, throttles, ground_height_m)
        if packet is not None:
            return packet
    return _encode_state_flat(t, real_time_s, r, v, euler_ned, w_flu, geodetic, throttles, ground_height_m)


def _encode_state_flat(
    t: float,
    real_time_s: float,
    r: Vec3,
    v: Vec3,
    euler_ned: Vec3,
    w_flu: Vec3,
    geodetic: Vec3,
    throttles: tuple[float, ...],
    ground_height_m: float = 0.0,
) -> bytes:
    """encode_state's packet, packed in one go (the sim node's hot path); the same bytes
    (a test holds them equal), with this module's own enu_to_xplane_local, frames'
    flu_to_frd and units' m_to_ft inlined, and math.degrees as its own product."""
    roll, pitch, heading = euler_ned
    hd = heading * _R2D % 360.0
    lat, lon, h = geodetic
    h_ft, msl_ft = h / _M_PER_FT, (h + ground_height_m) / _M_PER_FT
    p, q, rr = w_flu[0], -w_flu[1], -w_flu[2]
    return _STATE_PACK.pack(
        b"DATA\x00",
        REC_TIMES,
        real_time_s,
        t,
        t,
        t,
        _NV,
        _NV,
        _NV,
        _NV,
        REC_RATES,
        q,
        p,
        rr,
        _NV,
        _NV,
        _NV,
        _NV,
        _NV,
        REC_ATTITUDE,
        pitch * _R2D,
        roll * _R2D,
        hd,
        hd,
        _NV,
        _NV,
        _NV,
        _NV,
        REC_GEO,
        lat * _R2D,
        lon * _R2D,
        msl_ft,
        h_ft,
        0.0,
        msl_ft,
        _NV,
        _NV,
        REC_LOCAL,
        r[0],
        r[2],
        -r[1],
        v[0],
        v[2],
        -v[1],
        _NV,
        _NV,
        REC_THROTTLE_ACT,
        *(throttles if len(throttles) == THROTTLE_SLOTS else slots(throttles)),
    )


def decode_state(buf: bytes) -> SimState:
    """SimState from a state packet; position from record 21 (float32 keeps sub-mm there).

    The sim node's own layout (records 1, 16, 17, 20, 21, 26 in that order) is unpacked in
    one go, by bridge/_wire.c when it is built (the same doubles; a test holds them equal);
    any other valid DATA packet takes the general path (_decode_state).
    """
    if _compiled is not None:
        fields = _wire_decode_state(buf)
        if fields is not None:
            if len(buf) == _STATE_SIZE:
                return _tuple_new(SimState, fields)
            return _tuple_new(SimState, (*fields[:7], _sensor_records(buf, _STATE_SIZE)))
    return _decode_state(buf)


def _decode_state(buf: bytes) -> SimState:
    """decode_state in Python alone: the reference of bridge/_wire.c's."""
    n = len(buf)
    size = _STATE_STRUCT.size
    if n >= size and buf[:4] == b"DATA" and (n - size) % RECORD.size == 0:
        v = _STATE_READ.unpack_from(buf)
        if v[_STATE_READ_LAYOUT] == STATE_LAYOUT:
            # One sum is finite exactly when every term is (float32 values cannot overflow
            # a double's sum; NaN and infinity propagate): cheaper than a test per value.
            if isfinite(sum(v[1:35])):
                lx, ly, lz, lvx, lvy, lvz = v[29:35]
                # The same as the general path below (a test holds them equal), with this
                # module's own xplane_local_to_enu and frames.frd_to_flu inlined; record 16
                # is Q, P, R.
                return _tuple_new(
                    SimState,
                    (
                        v[2],
                        (lx, -lz, ly),
                        (lvx, -lvz, lvy),
                        (v[16] * _D2R, v[15] * _D2R, v[17] * _D2R),
                        (v[9], -v[8], -v[10]),
                        (v[22] * _D2R, v[23] * _D2R, v[25] * _M_PER_FT),
                        v[36:44],
                        None if n == size else _sensor_records(buf, size),
                    ),
                )
            raise XPlaneDecodeError("non_finite", "state packet holds NaN or infinity")
    rec = decode_data(buf)
    missing = [i for i in _STATE_RECORDS if i not in rec]
    if missing:
        raise XPlaneDecodeError("state_records", f"state packet lacks record(s) {missing}")
    vals = [v for i in _STATE_RECORDS for v in rec[i][:6]]
    if not all(math.isfinite(x) for x in vals):
        raise XPlaneDecodeError("non_finite", "state packet holds NaN or infinity")
    times, rates, att, geo, loc = (rec[i] for i in _STATE_RECORDS)
    q, p, r = rates[0], rates[1], rates[2]
    act = rec.get(REC_THROTTLE_ACT, (NO_VALUE,) * THROTTLE_SLOTS)
    return SimState(
        t=times[1],
        r=xplane_local_to_enu((loc[0], loc[1], loc[2])),
        v=xplane_local_to_enu((loc[3], loc[4], loc[5])),
        euler_ned=(math.radians(att[1]), math.radians(att[0]), math.radians(att[2])),
        w=frames.frd_to_flu((p, q, r)),
        geodetic=(math.radians(geo[0]), math.radians(geo[1]), units.ft_to_m(geo[3])),
        throttles=act,
        sensors={i: vals for i, vals in rec.items() if i in SENSOR_RECORDS} or None,
    )


def _sensor_records(buf: bytes, offset: int) -> dict[int, tuple[float, ...]]:
    out = {}
    for off in range(offset, len(buf), RECORD.size):
        index, *vals = RECORD.unpack_from(buf, off)
        if index in SENSOR_RECORDS:
            out[index] = tuple(vals)
    return out


def encode_records(records: dict[int, tuple[float, ...]]) -> bytes:
    """Records (index -> up to 8 values, padded with -999) without a DATA header: what the
    sim node appends to its state packet (the sensor records)."""
    return b"".join(RECORD.pack(i, *(tuple(v) + (NO_VALUE,) * (8 - len(v)))) for i, v in records.items())


# --- throttle frames --------------------------------------------------------------------


def slots(throttles) -> tuple[float, ...]:
    """A vehicle's throttles in a record's THROTTLE_SLOTS slots, the unused ones 0."""
    n = len(throttles)
    if n > THROTTLE_SLOTS:
        raise ValueError(f"X-Plane's record holds {THROTTLE_SLOTS} throttles, got {n}")
    return tuple(throttles) + (0.0,) * (THROTTLE_SLOTS - n)


def encode_throttles(throttles: tuple[float, ...], frame_time_s: float | None = None) -> bytes:
    """Throttle command (record 25); with frame_time_s, record 1 carries the frame counter.
    Fewer throttles than slots are padded with 0 (slots)."""
    if len(throttles) != THROTTLE_SLOTS:
        throttles = slots(throttles)
    if frame_time_s is not None:  # the lockstep frame, packed in one go
        if _compiled is not None:
            packet = _wire_encode_frame(throttles, frame_time_s)
            if packet is not None:
                return packet
        return _FRAME_PACK.pack(
            b"DATA\x00", REC_TIMES, NO_VALUE, frame_time_s, _NV, _NV, _NV, _NV, _NV, _NV, REC_THROTTLE_CMD, *throttles
        )
    records: dict[int, tuple[float, ...]] = {}
    if frame_time_s is not None:
        records[REC_TIMES] = (NO_VALUE, frame_time_s)
    records[REC_THROTTLE_CMD] = tuple(throttles)
    return encode_data(records)


_FRAME_STRUCT = struct.Struct("<5xi8fi8f")  # a lockstep throttle frame: record 1 then record 25
_FRAME_PACK = struct.Struct("<5si8fi8f")


def decode_throttles(buf: bytes, n: int = THROTTLE_SLOTS) -> tuple[float | None, tuple[float | None, ...]]:
    """(frame time s or None, the first n throttles) from a DATA packet with record 25.

    A throttle slot of -999 is None ("leave as it is"); slots past n are ignored. Raises
    XPlaneDecodeError if there is no record 25, if a record is one the sim does not take,
    or a value it takes is not finite.
    """
    frame = decode_lockstep_frame(buf)
    if frame is not None:
        return frame if n == THROTTLE_SLOTS else (frame[0], frame[1][:n])
    rec = decode_data(buf)
    unknown = [i for i in rec if i not in (REC_TIMES, REC_THROTTLE_CMD)]
    if unknown:
        raise XPlaneDecodeError("unknown_record", f"DATA record {unknown[0]} is not an input the sim takes")
    if REC_THROTTLE_CMD not in rec:
        raise XPlaneDecodeError("no_throttle", "DATA input without record 25 (throttle)")
    thr = rec[REC_THROTTLE_CMD][:n]
    if not all(math.isfinite(x) for x in thr):
        raise XPlaneDecodeError("non_finite", "throttle NaN or infinity")
    t = None
    if REC_TIMES in rec:
        t = rec[REC_TIMES][1]
        if not math.isfinite(t) or t == NO_VALUE:
            raise XPlaneDecodeError("non_finite", "frame time NaN, infinity or missing")
    return t, tuple(None if x == NO_VALUE else x for x in thr)


def decode_lockstep_frame(buf: bytes) -> tuple[float, tuple[float, ...]] | None:
    """(frame time s, THROTTLE_SLOTS throttles) of a lockstep throttle frame with every value
    finite and given; None for any other packet (decode_throttles then says what it is).
    bridge/_wire.c's when it is built, else _decode_lockstep_frame's: the same values."""
    if _compiled is not None:
        frame = _wire_decode_frame(buf)
        if frame is not None:
            return frame
    return _decode_lockstep_frame(buf)


def _decode_lockstep_frame(buf: bytes) -> tuple[float, tuple[float, ...]] | None:
    """decode_lockstep_frame in Python alone: the reference of bridge/_wire.c's."""
    if len(buf) != _FRAME_STRUCT.size or buf[:4] != b"DATA":
        return None
    v = _FRAME_STRUCT.unpack(buf)
    thr = v[10:18]
    if (
        v[0] != REC_TIMES
        or v[9] != REC_THROTTLE_CMD
        or not isfinite(sum(thr) + v[2])
        or v[2] == NO_VALUE
        or NO_VALUE in thr
    ):
        return None
    return v[2], thr


def frame_index(t: float, rate_hz: float) -> int:
    return int(round(t * rate_hz))


# --- DSEL (select data output) -------------------------------------------------------------


def encode_dsel(records: tuple[int, ...] = STATE_LAYOUT) -> bytes:
    """Ask for DATA output of these records (default: the sim node's whole state)."""
    return b"DSEL\x00" + struct.pack(f"<{len(records)}i", *records)


def decode_dsel(buf: bytes) -> tuple[int, ...]:
    """The record indices a DSEL asks for."""
    if bytes(buf[:4]) != b"DSEL" or (len(buf) - HEADER_LEN) % 4:
        raise XPlaneDecodeError("dsel_length", f"DSEL of {len(buf)} bytes is not 5 + 4 n")
    return struct.unpack_from(f"<{(len(buf) - HEADER_LEN) // 4}i", buf, HEADER_LEN)


# --- RREF / DREF --------------------------------------------------------------------------


def encode_rref_request(freq: int, index: int, name: str) -> bytes:
    raw = name.encode("ascii") + b"\x00"
    if len(raw) > 400:
        raise ValueError(f"dataref name longer than 399 bytes: {name!r}")
    return b"RREF\x00" + _RREF_HEAD.pack(freq, index) + raw.ljust(400, b" ")


def decode_rref_request(buf: bytes) -> tuple[int, int, str]:
    """(freq per second, index, dataref name)."""
    if len(buf) != RREF_LEN:
        raise XPlaneDecodeError("rref_length", f"RREF request of {len(buf)} bytes, expected {RREF_LEN}")
    freq, index = _RREF_HEAD.unpack_from(buf, HEADER_LEN)
    if freq < 0 or freq > 1000:
        raise XPlaneDecodeError("rref_freq", f"RREF frequency {freq} outside 0..1000")
    return freq, index, _cstr(buf[13:])


def encode_rref_reply(pairs: list[tuple[int, float]]) -> bytes:
    return b"RREF," + b"".join(_PAIR.pack(i, v) for i, v in pairs)


def decode_rref_reply(buf: bytes) -> list[tuple[int, float]]:
    if bytes(buf[:4]) != b"RREF" or (len(buf) - HEADER_LEN) % _PAIR.size:
        raise XPlaneDecodeError("rref_reply", "malformed RREF reply")
    return [_PAIR.unpack_from(buf, o) for o in range(HEADER_LEN, len(buf), _PAIR.size)]


def encode_dref(name: str, value: float) -> bytes:
    raw = name.encode("ascii") + b"\x00"
    if len(raw) > 500:
        raise ValueError(f"dataref name longer than 499 bytes: {name!r}")
    return b"DREF\x00" + struct.pack("<f", value) + raw.ljust(500, b" ")


def decode_dref(buf: bytes) -> tuple[float, str]:
    """(value, name) from a DREF packet; the name may end in "[n]"."""
    if len(buf) != DREF_LEN:
        raise XPlaneDecodeError("dref_length", f"DREF packet of {len(buf)} bytes, expected {DREF_LEN}")
    (value,) = struct.unpack_from("<f", buf, HEADER_LEN)
    if not math.isfinite(value):
        raise XPlaneDecodeError("non_finite", "DREF value NaN or infinity")
    return value, _cstr(buf[9:])


def _cstr(raw: bytes) -> str:
    raw = bytes(raw).split(b"\x00", 1)[0]
    try:
        return raw.decode("ascii").strip()
    except UnicodeDecodeError:
        raise XPlaneDecodeError("dataref_name", "dataref name is not ASCII") from None


_INDEXED = re.compile(r"^(.*)\[(\d+)\]$")


def split_index(name: str) -> tuple[str, int | None]:
    """'a/b[3]' -> ('a/b', 3); 'a/b' -> ('a/b', None)."""
    m = _INDEXED.match(name)
    return (m.group(1), int(m.group(2))) if m else (name, None)


# --- datarefs the sim node serves (X-Plane's names and units) --------------------------------

POS = "sim/flightmodel/position/"
THROTTLE_DATAREFS = ("sim/flightmodel/engine/ENGN_thro_use", "sim/flightmodel/engine/ENGN_thro")


def dataref_value(name: str, s: SimState | None, *, t: float, throttles_cmd: tuple[float, ...]) -> float | None:
    """The value of a readable dataref from the state, in X-Plane's units; None if unknown."""
    base, idx = split_index(name)
    if base in THROTTLE_DATAREFS:
        i = idx or 0
        return throttles_cmd[i] if 0 <= i < len(throttles_cmd) else None
    if base == "sim/time/total_running_time_sec" or base == "sim/time/total_flight_time_sec":
        return t
    if s is None or not base.startswith(POS):
        return None
    key = base[len(POS) :]
    x, y, z = enu_to_xplane_local(s.r)
    vx, vy, vz = enu_to_xplane_local(s.v)
    roll, pitch, heading = s.euler_ned
    p, q, r = frames.flu_to_frd(s.w)
    table = {
        "local_x": x,
        "local_y": y,
        "local_z": z,
        "local_vx": vx,
        "local_vy": vy,
        "local_vz": vz,
        "latitude": math.degrees(s.geodetic[0]),
        "longitude": math.degrees(s.geodetic[1]),
        "elevation": s.geodetic[2],
        "y_agl": s.geodetic[2],
        "theta": math.degrees(pitch),
        "phi": math.degrees(roll),
        "psi": math.degrees(heading) % 360.0,
        "true_theta": math.degrees(pitch),
        "true_phi": math.degrees(roll),
        "true_psi": math.degrees(heading) % 360.0,
        "P": math.degrees(p),
        "Q": math.degrees(q),
        "R": math.degrees(r),
        "Prad": p,
        "Qrad": q,
        "Rrad": r,
        "groundspeed": math.hypot(s.v[0], s.v[1]),
        "vh_ind": s.v[2],
    }
    return table.get(key)


def is_readable(name: str) -> bool:
    base, idx = split_index(name)
    if base in THROTTLE_DATAREFS:
        return idx is None or 0 <= idx < THROTTLE_SLOTS
    return base in ("sim/time/total_running_time_sec", "sim/time/total_flight_time_sec") or (
        base.startswith(POS) and base[len(POS) :] in _READABLE
    )


_READABLE = frozenset(
    (
        "local_x local_y local_z local_vx local_vy local_vz latitude longitude elevation y_agl "
        "theta phi psi true_theta true_phi true_psi P Q R Prad Qrad Rrad groundspeed vh_ind"
    ).split()
)


if _compiled is not None:
    # the same doubles as this module multiplies by, so both paths give the same bits
    _compiled.setup(_D2R, _R2D, _M_PER_FT, NO_VALUE)
    _wire_decode_state, _wire_encode_state = _compiled.decode_state, _compiled.encode_state
    _wire_decode_frame, _wire_encode_frame = _compiled.decode_frame, _compiled.encode_frame
