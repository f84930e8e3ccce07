"""X-Plane's UDP format at the byte level, and the decoders against arbitrary input."""

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import units, xplane


def test_data_packet_layout():
    pkt = xplane.encode_data({25: (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)})
    assert pkt[:5] == b"DATA\x00"
    assert len(pkt) == 5 + 36
    assert struct.unpack("<i", pkt[5:9]) == (25,)
    assert struct.unpack("<8f", pkt[9:41]) == pytest.approx((0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8))


def test_short_records_are_padded_with_no_value():
    pkt = xplane.encode_data({1: (1.0, 2.0)})
    assert struct.unpack("<8f", pkt[9:41])[2:] == (-999.0,) * 6


def test_any_fifth_byte_is_accepted():
    pkt = bytearray(xplane.encode_data({25: (0.5,) * 8}))
    pkt[4] = ord("*")  # X-Plane 9 sent "DATA*"
    assert xplane.decode_data(bytes(pkt))[25][0] == 0.5


def test_throttle_frame_carries_its_time_in_record_1():
    pkt = xplane.encode_throttles((0.1,) * 8, frame_time_s=17 / 90)
    rec = xplane.decode_data(pkt)
    assert list(rec) == [1, 25]
    assert rec[1][1] == pytest.approx(17 / 90)
    t, thr = xplane.decode_throttles(pkt)
    assert xplane.frame_index(t, 90.0) == 17
    assert thr == pytest.approx((0.1,) * 8)


def test_frame_counter_survives_float32_for_a_day():
    k = 90 * 86400
    t, _ = xplane.decode_throttles(xplane.encode_throttles((0.0,) * 8, k / 90.0))
    assert xplane.frame_index(t, 90.0) == k


def test_no_value_throttle_means_leave_as_is():
    pkt = xplane.encode_data({25: (0.3, -999.0, -999.0, -999.0, -999.0, -999.0, -999.0, -999.0)})
    t, thr = xplane.decode_throttles(pkt)
    assert t is None and thr[0] == pytest.approx(0.3) and thr[1:] == (None,) * 7


def test_state_packet_units_and_axes():
    r, v = (10.0, -3.0, 2.0), (0.5, 0.25, -0.1)  # ENU
    euler = (math.radians(5), math.radians(-3), math.radians(90))
    w = (0.1, 0.2, 0.3)  # FLU
    geo = (math.radians(-23.2), math.radians(-45.9), 2.0)
    pkt = xplane.encode_state(1.5, 1.6, r, v, euler, w, geo, (0.09,) * 8)
    rec = xplane.decode_data(pkt)
    assert rec[21][:3] == pytest.approx((10.0, 2.0, 3.0))  # OpenGL x east, y up, z south
    assert rec[21][3:6] == pytest.approx((0.5, -0.1, -0.25))
    assert rec[17][:3] == pytest.approx((-3.0, 5.0, 90.0))  # pitch, roll, heading in deg
    assert rec[16][:3] == pytest.approx((-0.2, 0.1, -0.3))  # Q, P, R in FRD
    assert rec[20][0] == pytest.approx(-23.2) and rec[20][3] == pytest.approx(2.0 / 0.3048, rel=1e-6)
    s = xplane.decode_state(pkt)
    assert s.t == 1.5
    assert s.r == pytest.approx(r) and s.v == pytest.approx(v)
    assert s.euler_ned == pytest.approx(euler) and s.w == pytest.approx(w)


def test_xplane_local_axes():
    # X-Plane OpenGL: x east, y up, z south.
    assert xplane.enu_to_xplane_local((1.0, 2.0, 3.0)) == (1.0, 3.0, -2.0)
    assert xplane.xplane_local_to_enu((1.0, 3.0, -2.0)) == (1.0, 2.0, 3.0)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1e4, 1e4), min_size=17, max_size=17), st.floats(0, 1e5))
def test_hot_paths_agree_with_the_general_ones(vals, t):
    r, v, w = tuple(vals[0:3]), tuple(vals[3:6]), tuple(vals[6:9])
    euler = (math.radians(vals[9] % 90), math.radians(vals[10] % 90), math.radians(vals[11] % 360))
    geo = (math.radians(vals[12] % 80), math.radians(vals[13] % 180), vals[14])
    thr = tuple(abs(x) % 1 for x in vals[9:17])
    fast = xplane.encode_state_flat(t, 1.0, r, v, euler, w, geo, thr)
    assert fast == xplane.encode_state(t, 1.0, r, v, euler, w, geo, thr)
    rec = xplane.decode_data(fast)
    shuffled = xplane.encode_data({k: rec[k] for k in (21, 26, 1, 20, 17, 16)})  # not the sim's own order
    assert xplane.decode_state(fast) == xplane.decode_state(shuffled)
    frame = xplane.encode_throttles(thr, t)
    assert xplane.decode_throttles(frame) == xplane.decode_throttles(
        xplane.encode_data({25: xplane.decode_data(frame)[25], 1: xplane.decode_data(frame)[1]})
    )


@settings(max_examples=500, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_the_state_encoders_factor_is_math_degrees_bit_for_bit(x):
    assert struct.pack("<d", x * units.DEG_PER_RAD) == struct.pack("<d", math.degrees(x))


def test_rref_request_and_reply_bytes():
    req = xplane.encode_rref_request(30, 7, "sim/flightmodel/position/elevation")
    assert len(req) == 413 and req[:5] == b"RREF\x00"
    assert struct.unpack("<ii", req[5:13]) == (30, 7)
    assert xplane.decode_rref_request(req) == (30, 7, "sim/flightmodel/position/elevation")
    rep = xplane.encode_rref_reply([(7, 2.5), (8, -1.0)])
    assert rep[:5] == b"RREF," and len(rep) == 5 + 16
    assert xplane.decode_rref_reply(rep) == [(7, 2.5), (8, -1.0)]


def test_dref_name_cut_at_nul_trailing_spaces_and_index():
    raw = b"DREF0" + struct.pack("<f", 0.75) + b"sim/flightmodel/engine/ENGN_thro_use[5]  \x00junk"
    raw = raw.ljust(509, b" ")
    value, name = xplane.decode_dref(raw)
    assert value == 0.75 and name == "sim/flightmodel/engine/ENGN_thro_use[5]"
    assert xplane.split_index(name) == ("sim/flightmodel/engine/ENGN_thro_use", 5)
    assert xplane.split_index("sim/x") == ("sim/x", None)


@pytest.mark.parametrize(
    "bad,kind",
    [
        (b"DATA\x00" + b"\x00" * 35, "data_length"),
        (b"DATA\x00", "data_length"),
        (xplane.encode_data({99: (0.0,) * 8, 25: (0.0,) * 8}), "unknown_record"),
        (xplane.encode_data({25: (math.nan,) + (0.0,) * 7}), "non_finite"),
        (xplane.encode_data({1: (0.0, math.inf), 25: (0.0,) * 8}), "non_finite"),
        (xplane.encode_data({1: (0.0, 1.0)}), "no_throttle"),
    ],
)
def test_bad_throttle_frames_are_named(bad, kind):
    with pytest.raises(xplane.XPlaneDecodeError) as exc:
        xplane.decode_throttles(bad)
    assert exc.value.kind == kind


def test_bad_rref_and_dref_lengths():
    with pytest.raises(xplane.XPlaneDecodeError, match="413"):
        xplane.decode_rref_request(b"RREF\x00" + b"\x00" * 20)
    with pytest.raises(xplane.XPlaneDecodeError, match="509"):
        xplane.decode_dref(b"DREF\x00" + b"\x00" * 20)


def test_datarefs_in_xplane_units():
    s = xplane.SimState(
        3.0,
        (1.0, 2.0, 3.0),
        (0.0, 0.0, 1.0),
        (0.0, 0.0, math.radians(90)),
        (0.0, 0.0, 0.1),
        (math.radians(-23.2), math.radians(-45.9), 3.0),
        (0.1,) * 8,
    )

    def val(n):
        return xplane.dataref_value(n, s, t=3.0, throttles_cmd=(0.2,) * 8)

    assert val("sim/flightmodel/position/local_y") == 3.0  # up
    assert val("sim/flightmodel/position/local_z") == -2.0  # south
    assert val("sim/flightmodel/position/elevation") == 3.0
    assert val("sim/flightmodel/position/psi") == pytest.approx(90.0)
    assert val("sim/flightmodel/position/R") == pytest.approx(math.degrees(-0.1))  # deg/s, FRD
    assert val("sim/flightmodel/engine/ENGN_thro_use[3]") == 0.2
    assert val("sim/flightmodel/position/nonsense") is None
    assert xplane.is_readable("sim/flightmodel/position/local_vx")
    assert not xplane.is_readable("sim/flightmodel/engine/ENGN_thro_use[8]")


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600))
def test_decoders_never_raise_anything_but_decode_errors(buf):
    for decode in (
        xplane.decode_data,
        xplane.decode_throttles,
        xplane.decode_state,
        xplane.decode_rref_request,
        xplane.decode_dref,
        xplane.decode_rref_reply,
    ):
        try:
            decode(buf)
        except xplane.XPlaneDecodeError:
            pass


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, width=32), min_size=8, max_size=8), st.integers(0, 10_000_000))
def test_throttle_frame_round_trip(values, k):
    t, thr = xplane.decode_throttles(xplane.encode_throttles(tuple(values), k / 90.0))
    assert xplane.frame_index(t, 90.0) == k
    assert thr == tuple(None if v == -999.0 else v for v in values)


def test_lockstep_throttle_frame_is_the_general_encoding():
    thr = (0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 1.0)
    assert xplane.encode_throttles(thr, 2.5) == xplane.encode_data({1: (xplane.NO_VALUE, 2.5), 25: thr})
    # A quadrotor's frame: its four throttles, the unused slots 0, which a 4-rotor sim ignores.
    quad = xplane.encode_throttles(thr[:4], 2.5)
    assert quad == xplane.encode_data({1: (xplane.NO_VALUE, 2.5), 25: thr[:4] + (0.0,) * 4})
    assert xplane.decode_throttles(quad, 4) == (2.5, thr[:4])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_hot_paths_reject_non_finite_values(bad):
    pkt = bytearray(
        xplane.encode_state_flat(
            1.0, 0.0, (1.0, 2.0, 3.0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.1, 0.2, 3.0), (0.1,) * 8
        )
    )
    for off in (5 + 4 + 4, 5 + 4 * 36 + 4 + 8):  # record 1's total time; record 21's z
        p = bytearray(pkt)
        struct.pack_into("<f", p, off, bad)
        with pytest.raises(xplane.XPlaneDecodeError):
            xplane.decode_state(bytes(p))
    frame = bytearray(xplane.encode_throttles((0.1,) * 8, 1.0))
    struct.pack_into("<f", frame, 5 + 36 + 4 + 12, bad)  # throttle 4
    with pytest.raises(xplane.XPlaneDecodeError):
        xplane.decode_throttles(bytes(frame))


def test_dsel_bytes():
    pkt = xplane.encode_dsel()
    assert pkt[:5] == b"DSEL\x00" and struct.unpack("<6i", pkt[5:]) == (1, 16, 17, 20, 21, 26)
    assert xplane.decode_dsel(pkt) == xplane.STATE_LAYOUT
    with pytest.raises(xplane.XPlaneDecodeError):
        xplane.decode_dsel(pkt[:-1])
