"""The leader link's hot decoder against pymavlink's own parser."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import mavlink_io


@settings(max_examples=100, deadline=None)
@given(st.floats(0, 3600), st.lists(st.floats(-1e4, 1e4), min_size=6, max_size=6), st.integers(1, 255))
def test_fast_local_position_agrees_with_pymavlink(t, vals, sysid):
    mav = mavlink_io.encoder(sysid)
    pkt = mavlink_io.encode_local_position(mav, t, tuple(vals[:3]), tuple(vals[3:]))
    (msg,) = mavlink_io.parse_datagram(mavlink_io.parser(), pkt)
    assert mavlink_io.fast_local_position(pkt) == mavlink_io.decode_local_position(msg)


def test_fast_local_position_refuses_a_damaged_datagram():
    pkt = bytearray(mavlink_io.encode_local_position(mavlink_io.encoder(1), 1.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0)))
    assert mavlink_io.fast_local_position(bytes(pkt)) is not None
    pkt[14] ^= 0x01  # one bit of the payload
    assert mavlink_io.fast_local_position(bytes(pkt)) is None


@settings(max_examples=100, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.lists(st.floats(-1e3, 1e3), min_size=6, max_size=6),
    st.lists(st.integers(-(2**31), 2**31 - 1), min_size=4, max_size=4),
    st.lists(st.integers(-(2**15), 2**15 - 1), min_size=3, max_size=3),
    st.integers(0, 35999),
    st.integers(1, 255),
    st.integers(0, 255),
)
def test_fast_packer_gives_pymavlinks_bytes(ms, f, i32, i16, hdg, sysid, seq):
    """Trailing-zero truncation, header, CRC and sequence number as pymavlink makes them."""
    fast, slow = mavlink_io.encoder(sysid), mavlink_io.encoder(sysid)
    for wire, encode, fields in (
        (mavlink_io._LPN_WIRE, slow.local_position_ned_encode, (ms, *f)),
        (mavlink_io._ATTITUDE_WIRE, slow.attitude_encode, (ms, *f)),
        (mavlink_io._GPI_WIRE, slow.global_position_int_encode, (ms, *i32, *i16, hdg)),
        (mavlink_io._LPN_WIRE, slow.local_position_ned_encode, (0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
    ):
        fast.seq = slow.seq = seq
        assert mavlink_io._pack_fast(fast, wire, *fields) == mavlink_io.pack(slow, encode(*fields))
        assert fast.seq == slow.seq == (seq + 1) % 256


@settings(max_examples=100, deadline=None)
@given(
    st.floats(0, 3600),
    st.floats(-1.5, 1.5),
    st.floats(-3.1, 3.1),
    st.floats(-100, 5000),
    st.lists(st.floats(-30, 30), min_size=3, max_size=3),
    st.integers(1, 255),
    st.integers(0, 255),
)
def test_gps_raw_int_gives_pymavlinks_bytes(t, lat, lon, h, v, sysid, seq):
    """GPS_RAW_INT's fields go on the wire sorted by size, its extensions after them."""
    fast, slow = mavlink_io.encoder(sysid), mavlink_io.encoder(sysid)
    fast.seq = slow.seq = seq
    speed, cog = mavlink_io._course(tuple(v))
    expected = mavlink_io.pack(
        slow,
        slow.gps_raw_int_encode(
            int(round(t * 1e6)),
            3,
            int(round(math.degrees(lat) * 1e7)),
            int(round(math.degrees(lon) * 1e7)),
            int(round(h * 1000)),
            100,
            100,
            int(round(speed * 100)),
            cog,
            12,
        ),
    )
    assert mavlink_io.encode_gps_raw(fast, t, (lat, lon, h), tuple(v)) == expected
    (msg,) = mavlink_io.parse_datagram(mavlink_io.parser(), expected)
    assert msg.fix_type == 3 and msg.satellites_visible == 12


def test_a_field_list_out_of_wire_order_is_refused():
    with pytest.raises(ValueError, match="wire order"):
        mavlink_io._wire(mavlink_io.mavlink2.MAVLink_gps_raw_int_message)


def test_every_packet_of_a_node_has_the_next_sequence_number():
    mav = mavlink_io.encoder(3)
    seqs = [mavlink_io.encode_local_position(mav, k / 90, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))[4] for k in range(300)]
    assert seqs == [k % 256 for k in range(300)]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 3600), st.floats(-1e4, 1e4), st.floats(-50, 50)), min_size=1, max_size=64))
def test_a_batch_datagram_decodes_as_pymavlink_reads_it(samples):
    """A lockstep leader's batch: packets back to back in one datagram (how pymavlink reads a stream)."""
    mav = mavlink_io.encoder(1)
    buf = b"".join(mavlink_io.encode_local_position(mav, t, (x, -x, 2.0), (v, 0.0, -v)) for t, x, v in samples)
    slow = [mavlink_io.decode_local_position(m) for m in mavlink_io.parse_datagram(mavlink_io.parser(), buf)]
    assert mavlink_io.fast_local_positions(buf) == slow and len(slow) == len(samples)


def _packet_by_packet(buf):
    """fast_local_positions as fast_local_position, one packet at a time."""
    out, off, n = [], 0, len(buf)
    while off < n:
        end = off + 12 + buf[off + 1] if n - off >= 12 else n + 1
        sample = mavlink_io.fast_local_position(buf[off:end]) if end <= n else None
        if sample is None:
            return None
        out.append(sample)
        off = end
    return out or None


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 4), st.integers(0, 200), st.integers(0, 255), st.binary(max_size=40))
def test_a_batch_decodes_as_its_packets_do_one_at_a_time(count, at, value, tail):
    mav = mavlink_io.encoder(2)
    buf = bytearray(
        b"".join(mavlink_io.encode_local_position(mav, k / 90, (1.0, -2.0, 0.0), (0.5, 0.0, 0.0)) for k in range(count))
    )
    if buf and at < len(buf):
        buf[at] = value  # any byte of any packet, anything
    buf += tail if at % 2 else b""
    assert mavlink_io.fast_local_positions(bytes(buf)) == _packet_by_packet(bytes(buf))


def test_a_batch_with_anything_wrong_in_it_goes_to_the_general_path():
    mav = mavlink_io.encoder(1)
    pkts = [mavlink_io.encode_local_position(mav, k / 90, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0)) for k in range(3)]
    hb = mavlink_io.pack(mav, mav.heartbeat_encode(0, 0, 0, 0, 0))
    damaged = bytearray(pkts[1])
    damaged[14] ^= 0x01
    for bad in (pkts[0] + bytes(damaged) + pkts[2], pkts[0] + hb, pkts[0] + pkts[1][:-1], pkts[0] + b"\x00" * 5, b""):
        assert mavlink_io.fast_local_positions(bad) is None
