"""MAVLink on the inter-vehicle links: the leader's position as LOCAL_POSITION_NED.

The one place that turns the paper's ENU into MAVLink's north-east-down and back, and
simulated time into time_boot_ms. One MAVLink object encodes for a node (its sequence
numbers); each inbound link has its own parser (its own state, no sharing between vehicles).
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

os.environ.setdefault("MAVLINK20", "1")

import struct  # noqa: E402

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402
from pymavlink.generator.mavcrc import mcrf4xx, x25crc  # noqa: E402

from bridge import frames, units  # noqa: E402
from bridge.compiled import wire as _compiled  # noqa: E402  # the framing and batch decoder compiled, or None
from bridge.frames import Vec3  # noqa: E402

COMPONENT = mavlink2.MAV_COMP_ID_AUTOPILOT1


def encoder(system_id: int) -> mavlink2.MAVLink:
    """The MAVLink object a vehicle's node sends with (system id = vehicle number)."""
    if not 1 <= system_id <= 255:
        raise ValueError(f"MAVLink system id must be 1..255, got {system_id}")
    return mavlink2.MAVLink(None, srcSystem=system_id, srcComponent=COMPONENT)


def parser() -> mavlink2.MAVLink:
    p = mavlink2.MAVLink(None, srcSystem=255, srcComponent=0)
    p.robust_parsing = True
    return p


def time_boot_ms(t: float) -> int:
    return int(round(t * 1000.0))


def frame_of(ms: int, rate_hz: float) -> int:
    """Control-frame index of a time_boot_ms stamp (unique while the period exceeds 1 ms)."""
    return int(round(ms * rate_hz / 1000.0))


_HEADER = struct.Struct("<BBBBBBBHB")  # MAVLink 2: magic, len, incompat, compat, seq, sys, comp, msgid (24 bit)
_CRC = struct.Struct("<H")  # the checksum, after the payload


class _Wire(NamedTuple):
    msg_id: int
    crc_extra: int
    payload: struct.Struct  # fields in wire order
    extra_byte: bytes = b""  # crc_extra as the one byte the CRC runs over last
    ids: tuple[int, int] = (0, 0)  # msg_id as the header's 16-bit and 8-bit fields


def _wire(cls, wire_order: tuple[str, ...] | None = None) -> _Wire:
    """The fast packer takes the fields in declaration order: right only where that is
    the wire order too (checked here). For a message whose wire order differs (MAVLink
    sorts the fields by size), the caller passes them in `wire_order`, which must be the
    message's own."""
    order = list(cls.fieldnames) if wire_order is None else list(wire_order)
    if list(cls.ordered_fieldnames) != order:
        raise ValueError(f"{cls.msgname}: the fields are not given in wire order")
    return _Wire(cls.id, cls.crc_extra, cls.unpacker, bytes((cls.crc_extra,)), (cls.id & 0xFFFF, cls.id >> 16))


_LPN_WIRE = _wire(mavlink2.MAVLink_local_position_ned_message)
_ATTITUDE_WIRE = _wire(mavlink2.MAVLink_attitude_message)
_GPI_WIRE = _wire(mavlink2.MAVLink_global_position_int_message)
_GPS_RAW_WIRE = _wire(
    mavlink2.MAVLink_gps_raw_int_message,
    ("time_usec", "lat", "lon", "alt", "eph", "epv", "vel", "cog", "fix_type", "satellites_visible")
    + ("alt_ellipsoid", "h_acc", "v_acc", "vel_acc", "hdg_acc", "yaw"),  # the MAVLink 2 extensions
)


def pack(mav: mavlink2.MAVLink, msg) -> bytes:
    """The bytes of a pymavlink message, numbered by this node's sequence counter.

    pymavlink's msg.pack() leaves the counter alone (only MAVLink.send() moves it), and a
    ground station counts the gaps in it as lost packets."""
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return buf


def _pack_fast(mav: mavlink2.MAVLink, wire: _Wire, *fields) -> bytes | None:
    """The bytes pymavlink's pack() gives for an unsigned MAVLink 2 message (a test holds
    them equal), in a few calls (the framing in bridge/_wire.c when it is built); None when
    the encoder signs (pymavlink does that)."""
    if mav.signing.sign_outgoing:
        return None
    seq, packed = mav.seq, wire.payload.pack(*fields)
    if _wire_frame is not None:
        packet = _wire_frame(packed, seq, mav.srcSystem, mav.srcComponent, wire.msg_id, wire.crc_extra)
        if packet is not None:
            mav.seq = (seq + 1) % 256
            return packet
    payload = packed.rstrip(b"\0") or b"\0"  # MAVLink 2 drops trailing zeros
    body = _HEADER.pack(0xFD, len(payload), 0, 0, seq, mav.srcSystem, mav.srcComponent, *wire.ids) + payload
    mav.seq = (seq + 1) % 256
    return body + _CRC.pack(_crc16(body[1:] + wire.extra_byte))


def encode_local_position(mav: mavlink2.MAVLink, t: float, r_enu: Vec3, v_enu: Vec3) -> bytes:
    n, e, d = r_enu[1], r_enu[0], -r_enu[2]  # frames.enu_to_ned and time_boot_ms, inlined: the leader link's hot path
    vn, ve, vd = v_enu[1], v_enu[0], -v_enu[2]
    ms = int(round(t * 1000.0))
    return _pack_fast(mav, _LPN_WIRE, ms, n, e, d, vn, ve, vd) or pack(
        mav, mav.local_position_ned_encode(ms, n, e, d, vn, ve, vd)
    )


def encode_attitude(mav: mavlink2.MAVLink, t: float, euler_ned: Vec3, w_flu: Vec3) -> bytes:
    """ATTITUDE: roll, pitch, yaw (rad, yaw in (-pi, pi]) and body rates (FRD)."""
    roll, pitch, heading = euler_ned
    p, q, r = frames.flu_to_frd(w_flu)
    yaw = math.atan2(math.sin(heading), math.cos(heading))
    ms = time_boot_ms(t)
    return _pack_fast(mav, _ATTITUDE_WIRE, ms, roll, pitch, yaw, p, q, r) or pack(
        mav, mav.attitude_encode(ms, roll, pitch, yaw, p, q, r)
    )


def from_deg_e7(v: int) -> float:
    """A latitude or longitude in MAVLink's degE7 (int) -> degrees."""
    return v * 1e-7


def to_deg_e7(deg: float) -> int:
    """Degrees -> MAVLink's degE7 (int)."""
    return int(round(deg * 1e7))


def encode_global_position(mav: mavlink2.MAVLink, t: float, geodetic: Vec3, v_enu: Vec3, heading: float) -> bytes:
    """GLOBAL_POSITION_INT in its units: degE7, mm, cm/s NED, centidegrees."""
    lat, lon, h = geodetic
    vn, ve, vd = frames.enu_to_ned(v_enu)
    fields = (
        time_boot_ms(t),
        int(round(math.degrees(lat) * 1e7)),
        int(round(math.degrees(lon) * 1e7)),
        int(round(h * 1000)),
        int(round(h * 1000)),
        int(round(vn * 100)),
        int(round(ve * 100)),
        int(round(vd * 100)),
        int(round(math.degrees(heading) * 100)) % 36000,
    )
    return _pack_fast(mav, _GPI_WIRE, *fields) or pack(mav, mav.global_position_int_encode(*fields))


def _course(v_enu) -> tuple[float, int]:
    """(ground speed m/s, course over ground in cdeg, 65535 when not moving)."""
    speed = math.hypot(v_enu[0], v_enu[1])
    course = frames.heading_ned_from_yaw_enu(math.atan2(v_enu[1], v_enu[0]))  # rad, clockwise from north
    return speed, (int(round(math.degrees(course) * 100)) % 36000 if speed > 0.01 else 65535)


def encode_gps_fix(mav: mavlink2.MAVLink, t: float, fix, geodetic: Vec3 | None) -> bytes:
    """GPS_RAW_INT of a GNSS model's fix (controllers.sensors.Gnss) whose time of validity is
    t (s; time_usec says when the fix was true, its latency before it arrived): its fix type, position
    (`geodetic`: the fix's, lat rad, lon rad, h m; None without a fix), HDOP and VDOP
    (x100), the claimed accuracies h_acc, v_acc (mm) and vel_acc (mm/s), satellites."""
    unknown = 65535
    if geodetic is None or fix.fix_type < 3:
        return pack(
            mav,
            mav.gps_raw_int_encode(int(round(t * 1e6)), fix.fix_type, 0, 0, 0, unknown, unknown, unknown, unknown, 0),
        )
    lat, lon, h = geodetic
    speed, cog = _course(fix.v)
    return pack(
        mav,
        mav.gps_raw_int_encode(
            int(round(t * 1e6)),
            fix.fix_type,
            int(round(math.degrees(lat) * 1e7)),
            int(round(math.degrees(lon) * 1e7)),
            int(round(h * 1000)),
            min(unknown - 1, int(round(fix.hdop * 100))),
            min(unknown - 1, int(round(fix.vdop * 100))),
            int(round(speed * 100)),
            cog,
            fix.satellites,
            int(round(h * 1000)),
            int(round(fix.eph_m * 1000)),
            int(round(fix.epv_m * 1000)),
            int(round(fix.vel_sigma_m_s * 1000)),
        ),
    )


def encode_highres_imu(mav: mavlink2.MAVLink, t: float, f_flu: Vec3, w_flu: Vec3, mag_flu, baro_m) -> bytes:
    """HIGHRES_IMU: specific force (m/s^2) and rates (rad/s) in body FRD, as PX4 sends them
    (a hovering vehicle's zacc is about -g); the magnetometer (T in, gauss out, FRD) and the barometer
    (its pressure, hPa, from the ISA and its height, m) when fitted; fields_updated says which."""
    ax, ay, az = frames.flu_to_frd(f_flu)
    gx, gy, gz = frames.flu_to_frd(w_flu)
    updated = 0b111111
    mx = my = mz = 0.0
    if mag_flu is not None:
        mx, my, mz = (units.tesla_to_gauss(c) for c in frames.flu_to_frd(mag_flu))
        updated |= 0b111000000
    pressure = alt = 0.0
    if baro_m is not None:
        pressure = units.isa_pressure_pa(baro_m) / 100.0
        alt = baro_m
        updated |= (1 << 9) | (1 << 11)
    return pack(
        mav,
        mav.highres_imu_encode(
            int(round(t * 1e6)), ax, ay, az, gx, gy, gz, mx, my, mz, pressure, 0.0, alt, 15.0, updated, 0
        ),
    )


def encode_estimator_status(mav: mavlink2.MAVLink, t: float, health) -> bytes:
    """ESTIMATOR_STATUS of a controllers.estimate.Health: flags, innovation test ratios and
    1-sigma accuracies (m)."""
    return pack(
        mav,
        mav.estimator_status_encode(
            int(round(t * 1e6)),
            health.flags,
            health.vel_ratio,
            health.pos_horiz_ratio,
            health.pos_vert_ratio,
            health.mag_ratio,
            0.0,
            0.0,
            health.pos_horiz_accuracy_m,
            health.pos_vert_accuracy_m,
        ),
    )


def encode_gps_raw(mav: mavlink2.MAVLink, t: float, geodetic: Vec3, v_enu: Vec3) -> bytes:
    """GPS_RAW_INT of the true state (a 3D fix): degE7, mm, cm/s ground speed, cdeg course."""
    lat, lon, h = geodetic
    speed, cog = _course(v_enu)
    us, fix = int(round(t * 1e6)), mavlink2.GPS_FIX_TYPE_3D_FIX
    lat_e7, lon_e7 = to_deg_e7(math.degrees(lat)), to_deg_e7(math.degrees(lon))
    alt_mm, vel = int(round(h * 1000)), int(round(speed * 100))
    return _pack_fast(
        mav, _GPS_RAW_WIRE, us, lat_e7, lon_e7, alt_mm, 100, 100, vel, cog, fix, 12, 0, 0, 0, 0, 0, 0
    ) or pack(mav, mav.gps_raw_int_encode(us, fix, lat_e7, lon_e7, alt_mm, 100, 100, vel, cog, 12))


def encode_home(mav: mavlink2.MAVLink, geodetic: Vec3, r_enu: Vec3) -> bytes:
    """HOME_POSITION: where the vehicle started, degE7 and mm, and local NED (m)."""
    lat, lon, h = geodetic
    n, e, d = frames.enu_to_ned(r_enu)
    return pack(
        mav,
        mav.home_position_encode(
            int(round(math.degrees(lat) * 1e7)),
            int(round(math.degrees(lon) * 1e7)),
            int(round(h * 1000)),
            n,
            e,
            d,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
        ),
    )


class LeaderSample(NamedTuple):
    time_boot_ms: int
    r: Vec3  # m, ENU
    v: Vec3  # m/s, ENU
    system_id: int

    @property
    def t_s(self) -> float:
        """The sample's time, s (time_boot_ms is whole milliseconds)."""
        return self.time_boot_ms / 1000.0


def decode_local_position(msg) -> LeaderSample:
    return LeaderSample(
        msg.time_boot_ms,
        frames.ned_to_enu((msg.x, msg.y, msg.z)),
        frames.ned_to_enu((msg.vx, msg.vy, msg.vz)),
        msg.get_srcSystem(),
    )


def parse_datagram(p: mavlink2.MAVLink, buf: bytes) -> list:
    """The messages of one UDP datagram. A datagram is whole, so the parser starts clean:
    a garbage datagram that ends in half a frame cannot swallow the start of the next one."""
    p.buf = bytearray()
    p.buf_index = 0
    p.expected_length = mavlink2.HEADER_LEN_V1 + 2
    p.have_prefix_error = False
    return p.parse_buffer(buf) or []


def valid_messages(p: mavlink2.MAVLink, buf: bytes, verifier, faults) -> list:
    """The valid messages of one datagram (with a signing verifier, only those correctly
    signed and fresh); what is dropped is counted in `faults` by kind."""
    try:
        msgs = parse_datagram(p, buf)
    except Exception:  # pymavlink raises its own MAVError on some garbage
        faults["mavlink_garbage"] += 1
        return []
    out = []
    for msg in msgs:
        if msg.get_type() == "BAD_DATA":
            faults["mavlink_bad_data"] += 1
        elif verifier is not None and not verifier.check(msg):
            faults["mavlink_rejected_signing"] += 1
        else:
            out.append(msg)
    return out


_LPN_LEN = _LPN_WIRE.payload.size  # 28 bytes, untruncated
_LPN_EXTRA_BYTE = bytes((_LPN_WIRE.crc_extra,))
_LPN_ID = _LPN_WIRE.msg_id
_LPN_UNPACK, _LPN_UNPACK_FROM = _LPN_WIRE.payload.unpack, _LPN_WIRE.payload.unpack_from
_tuple_new = tuple.__new__  # a NamedTuple from its fields' tuple, without its Python-level __new__
LPN_PACKET_MAX = 12 + _LPN_LEN + 13  # bytes of one LOCAL_POSITION_NED packet, signed


def _crc16(data: bytes) -> int:
    """MAVLink's CRC-16/MCRF4XX of data (fastcrc's one call when it is there)."""
    if mcrf4xx is not None:
        return mcrf4xx(data, 0xFFFF)
    return x25crc(data).crc


def fast_local_position(buf: bytes) -> LeaderSample | None:
    """One unsigned MAVLink 2 LOCAL_POSITION_NED datagram, decoded without pymavlink's
    byte-wise parser (the leader link's hot path); its CRC is checked. None when the
    datagram is anything else (signed, another message, several, damaged): the caller then
    takes the general path, which also counts what is wrong with it."""
    samples = fast_local_positions(buf)
    return samples[0] if samples is not None and len(samples) == 1 else None


WIRES = {
    w.msg_id: w for w in (_LPN_WIRE, _ATTITUDE_WIRE, _GPI_WIRE, _wire(mavlink2.MAVLink_statustext_message))
}  # what scan() can read


def scan(buf: bytes, wires: dict[int, _Wire]) -> list[tuple[int, int, tuple]]:
    """The MAVLink 2 packets of a datagram whose message ids `wires` has, as (msg_id,
    system id, fields in wire order), each checked by its CRC; the rest are stepped over
    (signed ones too: the signature is not checked). For a reader that wants a few
    messages of a busy stream (the live view) at a few microseconds a packet, not
    pymavlink's byte-wise parse. Stops at the first byte that does not start a packet."""
    out = []
    off, n = 0, len(buf)
    while n - off >= 12 and buf[off] == 0xFD:
        plen = buf[off + 1]
        end = off + 12 + plen + (13 if buf[off + 2] & 1 else 0)
        if end > n:
            break
        mid = buf[off + 7] | buf[off + 8] << 8 | buf[off + 9] << 16
        wire = wires.get(mid)
        if wire is not None and plen <= wire.payload.size:
            body = bytes(buf[off + 1 : off + 10 + plen])
            if _crc16(body + wire.extra_byte) == (buf[off + 10 + plen] | buf[off + 11 + plen] << 8):
                out.append((mid, buf[off + 5], wire.payload.unpack(body[9:].ljust(wire.payload.size, b"\0"))))
        off = end
    return out


def fast_local_positions(buf: bytes) -> list[LeaderSample] | None:
    """The samples of a datagram of one or more unsigned LOCAL_POSITION_NED packets back to
    back (a lockstep leader sends a batch's samples in one datagram), each decoded and
    checked as fast_local_position does (a test holds them equal), in one loop over the
    datagram (bridge/_wire.c's when it is built, the same values). None when any part of
    it is anything else."""
    if _wire_positions is not None:
        samples = _wire_positions(buf)
        if samples is not None:
            return samples
    return _fast_local_positions(buf)


def _fast_local_positions(buf: bytes) -> list[LeaderSample] | None:
    """fast_local_positions in Python alone: the reference of bridge/_wire.c's."""
    if not isinstance(buf, bytes):
        buf = bytes(buf)
    n = len(buf)
    if n == 0:
        return None
    out = []
    off = 0
    while off < n:
        if n - off < 12:
            return None
        plen = buf[off + 1]
        end = off + 12 + plen
        if (
            end > n
            or buf[off] != 0xFD
            or buf[off + 2] != 0
            or plen > _LPN_LEN
            or (buf[off + 7] | buf[off + 8] << 8 | buf[off + 9] << 16) != _LPN_ID
            or _crc16(buf[off + 1 : end - 2] + _LPN_EXTRA_BYTE) != (buf[end - 2] | buf[end - 1] << 8)
        ):
            return None
        if plen == _LPN_LEN:
            ms, x, y, z, vx, vy, vz = _LPN_UNPACK_FROM(buf, off + 10)
        else:  # MAVLink 2 dropped the payload's trailing zeros
            ms, x, y, z, vx, vy, vz = _LPN_UNPACK(buf[off + 10 : end - 2].ljust(_LPN_LEN, b"\0"))
        # frames.ned_to_enu, inlined
        out.append(_tuple_new(LeaderSample, (ms, (y, x, -z), (vy, vx, -vz), buf[off + 5])))
        off = end
    return out


_wire_frame = _wire_positions = None
if _compiled is not None and _LPN_ID == 32 and _LPN_WIRE.payload.format == "<Iffffff":
    # the compiled decoder knows LOCAL_POSITION_NED's id and wire layout (checked here against pymavlink's)
    _compiled.setup_mavlink(LeaderSample, _LPN_WIRE.crc_extra)
    _wire_frame, _wire_positions = _compiled.frame, _compiled.local_positions
