"""bridge/_wire.c, the compiled X-Plane hot paths, against bridge/xplane.py's Python ones: the
same bytes and the same doubles, to the bit, on any input; where the compiled path declines
(None), the Python path is what runs, with its own answer or error."""

import json
import math
import os
import struct
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import compiled as compiled_mod
from bridge import trajectory, xplane
from tests.conftest import skip_unless_compiled_expected

wire = compiled_mod.wire
compiled = pytest.mark.skipif(wire is None, reason="bridge/_wire.c is not built here: the Python paths alone run")


def bits(x):
    """A value as comparable bits: floats by their IEEE bytes (NaN's and -0.0's too)."""
    if isinstance(x, float):
        return struct.pack("<d", x)
    if isinstance(x, tuple):
        return tuple(bits(v) for v in x)
    return x


def test_the_compiled_module_is_built_where_a_compiler_was():
    # setup.py builds it where it can (optional): with a C compiler here, it must be in use
    skip_unless_compiled_expected()
    assert wire is not None and wire.available == 1


anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
flight = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, width=64)
vec = st.tuples(anything, anything, anything)
state_args = st.tuples(anything, anything, vec, vec, vec, vec, vec, st.tuples(*[anything] * 8), anything)
flight_args = st.tuples(flight, flight, *[st.tuples(flight, flight, flight)] * 5, st.tuples(*[flight] * 8), flight)


def python_encode(args):
    try:
        return xplane._encode_state_flat(*args)
    except (OverflowError, struct.error) as exc:
        return type(exc)


@compiled
@settings(max_examples=400, deadline=None)
@given(st.one_of(state_args, flight_args))
def test_the_state_packet_is_the_same_bytes(args):
    packet = wire.encode_state(*args)
    expected = python_encode(args)
    if packet is None:  # declined: only where Python raises (a value too large for float32)
        assert expected is OverflowError
    else:
        assert packet == expected
    assert (xplane.encode_state_flat(*args) if expected is not OverflowError else OverflowError) == expected


@compiled
def test_the_state_packet_declines_what_it_does_not_take():
    args = (1.0, 2.0, (1.0, 2.0, 3.0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.5, 0.5, 1.0), (0.5,) * 8, 0.0)
    assert wire.encode_state(*args) == xplane._encode_state_flat(*args)
    assert wire.encode_state(*args[:8]) is None  # the ground height is always given
    assert wire.encode_state(1, *args[1:]) is None  # an int: Python's own path
    assert wire.encode_state(*args[:7], (0.5,) * 4, 0.0) is None  # four rotors: Python pads the slots
    assert wire.encode_state(*args[:2], [1.0, 2.0, 3.0], *args[3:]) is None  # a list


floats32 = st.floats(width=32, allow_nan=True, allow_infinity=True)


def state_packet(values, extra_records: int = 0) -> bytes:
    """The sim node's layout with any float32 values in it (and extra records after it)."""
    body = b"".join(xplane.RECORD.pack(i, *values[8 * n : 8 * n + 8]) for n, i in enumerate(xplane.STATE_LAYOUT))
    extra = b"".join(xplane.RECORD.pack(240, *([1.0] * 8)) for _ in range(extra_records))
    return b"DATA\x00" + body + extra


@compiled
@settings(max_examples=400, deadline=None)
@given(st.lists(floats32, min_size=48, max_size=48), st.integers(0, 1))
def test_the_state_decodes_to_the_same_doubles(values, extra):
    buf = state_packet(values, extra)
    fields = wire.decode_state(buf)
    finite = all(math.isfinite(values[8 * r + k]) for r in range(5) for k in range(6))
    assert (fields is not None) == finite
    if fields is not None:
        assert bits(fields[:7]) == bits(tuple(xplane._decode_state(buf))[:7])
        assert bits(tuple(xplane.decode_state(buf))) == bits(tuple(xplane._decode_state(buf)))


@compiled
@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=0, max_size=300))
def test_any_other_datagram_is_left_to_the_python_path(buf):
    assert wire.decode_state(buf) is None or buf[:4] == b"DATA"
    assert wire.decode_frame(buf) is None or buf[:4] == b"DATA"
    if wire.decode_frame(buf) is not None:
        assert bits(wire.decode_frame(buf)) == bits(xplane._decode_lockstep_frame(buf))


@compiled
def test_a_state_of_another_layout_is_left_to_the_python_path():
    values = [0.5] * 48
    buf = bytearray(state_packet(values))
    assert wire.decode_state(bytes(buf)) is not None
    struct.pack_into("<i", buf, 5 + 36, 17)  # record 16 is now a second 17
    assert wire.decode_state(bytes(buf)) is None
    assert wire.decode_state(bytes(state_packet(values))[:-1]) is None  # a partial record


@compiled
@settings(max_examples=400, deadline=None)
@given(st.tuples(*[anything] * 8), anything)
def test_the_throttle_frame_is_the_same_bytes_both_ways(throttles, t):
    packet = wire.encode_frame(throttles, t)
    try:
        expected = xplane._FRAME_PACK.pack(
            b"DATA\x00",
            xplane.REC_TIMES,
            xplane.NO_VALUE,
            t,
            *[xplane.NO_VALUE] * 6,
            xplane.REC_THROTTLE_CMD,
            *throttles,
        )
    except OverflowError:
        assert packet is None
        return
    assert packet == expected
    assert bits(wire.decode_frame(packet)) == bits(xplane._decode_lockstep_frame(packet))


@compiled
def test_a_frame_with_a_slot_left_as_it_is_decodes_in_python():
    packet = xplane.encode_throttles((0.5, xplane.NO_VALUE) + (0.5,) * 6, 1.0)
    assert wire.decode_frame(packet) is None and xplane._decode_lockstep_frame(packet) is None


# --- MAVLink 2: the framing and the leader link's batches ---------------------------------

from bridge import mavlink_io  # noqa: E402

positions = st.tuples(st.integers(0, 2**32 - 1), *[floats32] * 6)


def lpn_datagram(samples, system: int = 2) -> bytes:
    """LOCAL_POSITION_NED packets of these (time_boot_ms, x, y, z, vx, vy, vz), back to back,
    framed by pymavlink itself."""
    mav = mavlink_io.mavlink2.MAVLink(None, srcSystem=system, srcComponent=1)
    return b"".join(mavlink_io.pack(mav, mav.local_position_ned_encode(*s)) for s in samples)


@compiled
@settings(max_examples=300, deadline=None)
@given(st.lists(positions, min_size=1, max_size=5), st.integers(1, 255))
def test_a_batch_of_samples_decodes_to_the_same_values(samples, system):
    buf = lpn_datagram(samples, system)
    got = wire.local_positions(buf)
    assert got is not None and bits(tuple(map(tuple, got))) == bits(
        tuple(map(tuple, mavlink_io._fast_local_positions(buf)))
    )
    assert all(type(s) is mavlink_io.LeaderSample and s.system_id == system for s in got)


@compiled
@settings(max_examples=300, deadline=None)
@given(st.lists(positions, min_size=1, max_size=3), st.integers(0, 200), st.integers(0, 255))
def test_a_damaged_batch_is_refused_as_the_python_path_refuses_it(samples, where, byte):
    buf = bytearray(lpn_datagram(samples))
    buf[where % len(buf)] = byte
    buf = bytes(buf)
    python = mavlink_io._fast_local_positions(buf)
    got = wire.local_positions(buf)
    assert (got is None) == (python is None)
    if got is not None:
        assert bits(tuple(map(tuple, got))) == bits(tuple(map(tuple, python)))


@compiled
@settings(max_examples=300, deadline=None)
@given(positions, st.integers(0, 255), st.integers(1, 255), st.integers(0, 255))
def test_a_packet_is_framed_as_pymavlink_frames_it(fields, seq, system, component):
    mav = mavlink_io.mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)
    mav.seq = seq
    ours = mavlink_io.encode_local_position(
        mav, fields[0] / 1000.0, (fields[2], fields[1], -fields[3]), (fields[5], fields[4], -fields[6])
    )
    ref = mavlink_io.mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)
    ref.seq = seq
    theirs = mavlink_io.pack(ref, ref.local_position_ned_encode(int(round(fields[0] / 1000.0 * 1000.0)), *fields[1:]))
    assert ours == theirs and mav.seq == ref.seq == (seq + 1) % 256


@compiled
def test_an_all_zero_payload_keeps_one_byte_and_a_bad_header_field_is_left_to_python():
    wire_ = mavlink_io._LPN_WIRE
    payload = wire_.payload.pack(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    packet = wire.frame(payload, 7, 1, 1, wire_.msg_id, wire_.crc_extra)
    assert len(packet) == 12 + 1 and packet[1] == 1
    assert wire.frame(payload, 256, 1, 1, wire_.msg_id, wire_.crc_extra) is None  # struct would raise
    assert wire.frame(b"", 0, 1, 1, wire_.msg_id, wire_.crc_extra) is None


def test_the_variable_rules_the_compiled_code_out():
    code = "from bridge import compiled, xplane, mavlink_io; print(compiled.wire, xplane._compiled, mavlink_io._wire_frame)"
    env = dict(os.environ, **{compiled_mod.VARIABLE: "1"})
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.split() == ["None", "None", "None"], out.stdout + out.stderr


@compiled
@pytest.mark.flight
def test_a_flight_on_the_python_paths_alone_is_the_same_to_the_byte(tmp_path, monkeypatch):
    from sil import launch

    runs = {}
    for name, pure in (("compiled", ""), ("python", "1")):
        monkeypatch.setenv(compiled_mod.VARIABLE, pure)  # the nodes' processes, forked from a fork server started here
        res = launch.run(vehicles=3, duration_s=4.0, out=tmp_path / name, plots=False, rrd=False, pack=None)
        assert res.returncode == 0, res.error
        # the rows hold every double as flown (throttles, thrust): the same bits both ways
        runs[name] = [
            (tmp_path / name / f).read_bytes() for f in ("trajectory.csv", *(f"vehicle{i}.rows" for i in (1, 2, 3)))
        ]
        sims = [json.loads((tmp_path / name / f"sim{i}.json").read_text()) for i in (1, 2, 3)]
        assert [s["compiled"] for s in sims] == [not pure] * 3  # each node ran the path asked for
        ctrls = [json.loads((tmp_path / name / f"vehicle{i}.json").read_text()) for i in (1, 2, 3)]
        # and each controller's cascade: the compiled one every period, or never
        assert [c["compiled_steps"] for c in ctrls] == [0 if pure else c["frames"] for c in ctrls]
    assert runs["compiled"] == runs["python"] and len(runs["python"][0]) > 10_000


# --- trajectory.csv's rows (trajectory.written) ----------------------------------------------
def tie_adjacent(k: int, step: int) -> float:
    """A value at a tie of the sixth decimal, or `step` ulps either side of it."""
    x = (k + 0.5) / 1e6
    for _ in range(abs(step)):
        x = math.nextafter(x, math.inf if step > 0 else -math.inf)
    return x


cell = st.one_of(
    st.none(),
    anything,
    st.floats(min_value=-1e4, max_value=1e4, width=64),
    st.builds(tie_adjacent, st.integers(-(10**10), 10**10), st.integers(-3, 3)),
    st.integers(-(2**70), 2**70),
    st.sampled_from([0.0, -0.0, 5e-7, -5e-7, 2.0**52 / 1e6, 4.6e9, 1e300, -1e-300, 5e-324]),
)


@st.composite
def csv_rows(draw):
    """Rows as derive() gives them: t, the vehicle (an int), cells, and an estimate's three
    cells that are all there or all empty."""
    width = draw(st.integers(5, 34))
    rows = []
    for _ in range(draw(st.integers(1, 6))):
        est = draw(st.one_of(st.just((None, None, None)), st.tuples(*[st.floats(width=64)] * 3)))
        cells = draw(st.tuples(*[cell] * (width - 5)))
        rows.append((draw(cell), draw(st.integers(-(2**40), 2**40)), *cells, *est))
    return rows


def python_written(rows):
    return "".join(trajectory.format_row(r) for r in rows), trajectory.round_as_written(rows).reshape(len(rows), -1)


@compiled
@settings(max_examples=400, deadline=None)
@given(csv_rows())
def test_the_rows_are_the_same_text_and_doubles_as_pythons(rows):
    want = python_written(rows)
    got = wire.csv_rows(rows, True)
    # these rows hold nothing it declines (test_rows_it_does_not_take...): no int past a
    # double's range, no vehicle past 2**53, only floats, ints and None
    assert got is not None
    text, values = got
    assert text == want[0]
    doubles = np.frombuffer(values, dtype=float).reshape(len(rows), -1)
    same_bits = doubles.view(np.int64) == want[1].view(np.int64)
    assert (same_bits | (np.isnan(doubles) & np.isnan(want[1]))).all()  # a NaN's payload is not kept
    assert wire.csv_rows(rows, False) == (None, values)  # the doubles alone: the same


@compiled
def test_rows_it_does_not_take_are_left_to_the_python_path():
    for rows in (
        [],  # nothing to write
        [(0.0, 1.0, 2.0)],  # a vehicle that is not an int
        [(0.0, True, 2.0)],  # a bool: "%d" % True is "1", but not the compiled path's
        [(0.0, 1, "2.0")],
        [(0.0, 1, 2.0), (0.0, 1)],  # rows of unequal length
        [[0.0, 1, 2.0]],  # not tuples
        ((0.0, 1, 2.0),),  # not a list
        [(0.0, 2**60, 2.0)],  # a vehicle beyond a double's integers
        [(0.0, 1, 10**400)],  # an int no double holds: Python's path raises OverflowError
    ):
        assert wire.csv_rows(rows, True) is None, rows
    assert trajectory.written([(0.0, 1.0, 2.0)])[0] == "0.000000,1,2.000000\n"  # the Python path's answer


@compiled
@pytest.mark.flight
def test_a_trajectory_merged_in_python_alone_is_the_same_to_the_byte(tmp_path, monkeypatch):
    from sil import launch, runfolder
    from sil import scenario as scenario_mod

    res = launch.run(vehicles=3, duration_s=2.0, out=tmp_path, plots=False, rrd=False)
    assert res.returncode == 0, res.error
    sc = scenario_mod.load(tmp_path / "scenario.toml")
    merged = {}
    for name, module in (("compiled", trajectory._compiled), ("python", None)):
        monkeypatch.setattr(trajectory, "_compiled", module)
        cols = runfolder.merge_trajectory(tmp_path, sc)
        metric_cols = runfolder.merge_trajectory(tmp_path, sc, write=False)
        merged[name] = ((tmp_path / "trajectory.csv").read_bytes(), cols, metric_cols)
    (csv_c, cols_c, met_c), (csv_p, cols_p, met_p) = merged["compiled"], merged["python"]
    assert csv_c == csv_p and csv_c.count(b"\n") == 1 + 3 * 181
    for got, want in ((cols_c, cols_p), (met_c, met_p)):
        assert got.keys() == want.keys()
        for c in want:
            assert np.array_equal(got[c], want[c], equal_nan=True), c
