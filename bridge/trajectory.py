"""trajectory.csv: one row per vehicle per control period, shared by the SIL and the reference.

Columns are named with their frame and unit: position and velocity in the paper's
S_R (ENU: x east, y north, z up); attitude as aviation Euler angles (roll right-wing-down,
pitch nose-up, heading clockwise from north) plus the paper's tilt phi (Eq. 20); body
rates p, q, r in the forward-right-down body frame as JSBSim, X-Plane and MAVLink give
them; throttles T1..Tn, one per rotor; the command r_d; the slot error ||r_rd + rho_d - r|| (Eq. 32 term).
"""

from __future__ import annotations

import csv
import functools
import math
import struct
from pathlib import Path

import numpy as np

from bridge import frames
from bridge.compiled import wire as _compiled  # rows written in compiled code, or None: Python's alone
from bridge.frames import tilt_deg_from_up_z  # the same formula the flight used

_BEFORE = (
    "t_s",
    "vehicle",
    "x_east_m",
    "y_north_m",
    "z_up_m",
    "vx_east_m_s",
    "vy_north_m_s",
    "vz_up_m_s",
    "roll_deg",
    "pitch_deg",
    "heading_deg",
    "tilt_deg",
    "p_rad_s",
    "q_rad_s",
    "r_rad_s",
)
_AFTER = (
    "f_cmd_n",
    "xd_east_m",
    "yd_north_m",
    "zd_up_m",
    "slot_error_m",
)
_ESTIMATE = ("xe_east_m", "ye_north_m", "ze_up_m")
_NO_ESTIMATE = (None, None, None)


# What each column holds (unit, then meaning): docs/reference.md's table is rendered from
# this (python -m analysis.docref), and a test holds it to columns(). "T{n}" stands for T1..Tn.
COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "t_s": ("s", "the flight's simulated time of the control period"),
    "vehicle": ("", "the vehicle's number (1 leads)"),
    "x_east_m": ("m", "position east of the scenario's origin (ENU, the paper's S_R)"),
    "y_north_m": ("m", "position north of the origin"),
    "z_up_m": ("m", "height above the ground"),
    "vx_east_m_s": ("m/s", "velocity east"),
    "vy_north_m_s": ("m/s", "velocity north"),
    "vz_up_m_s": ("m/s", "velocity up"),
    "roll_deg": ("deg", "roll, right wing down positive (aviation Euler angles)"),
    "pitch_deg": ("deg", "pitch, nose up positive"),
    "heading_deg": ("deg", "heading, clockwise from north"),
    "tilt_deg": ("deg", "the paper's tilt phi (Eq. 20): the angle between body up and world up"),
    "p_rad_s": ("rad/s", "roll rate, forward-right-down body frame (as JSBSim, X-Plane and MAVLink give it)"),
    "q_rad_s": ("rad/s", "pitch rate, FRD body frame"),
    "r_rad_s": ("rad/s", "yaw rate, FRD body frame"),
    "T{n}": (
        "",
        "rotor n's throttle command in [0, 1], one column per rotor of the fleet's largest airframe; empty "
        "for a vehicle with fewer rotors",
    ),
    "f_cmd_n": ("N", "the law's total thrust command"),
    "xd_east_m": ("m", "the command r_d given to the law: east"),
    "yd_north_m": ("m", "r_d north"),
    "zd_up_m": ("m", "r_d up"),
    "slot_error_m": ("m", "the distance from the vehicle's slot on the scenario's formation (Eq. 32's term)"),
    "xe_east_m": ("m", "the vehicle's own estimate of its position, east (empty with the truth profile)"),
    "ye_north_m": ("m", "the estimate, north"),
    "ze_up_m": ("m", "the estimate, up"),
}


def columns(rotors: int) -> tuple[str, ...]:
    """The columns of a trajectory.csv whose vehicles have at most `rotors` rotors: one
    throttle column T1..Tn per rotor (a vehicle with fewer rotors leaves the rest empty)."""
    return _BEFORE + tuple(f"T{j}" for j in range(1, rotors + 1)) + _AFTER + _ESTIMATE


def header(rotors: int) -> str:
    return ",".join(columns(rotors)) + "\n"


# A node's own log while it flies: one fixed-size binary record per control period with
# what it measured and commanded (all doubles), so writing it costs one pack and one write
# and a cut-off log loses at most a partial record. The launcher derives trajectory.csv's
# other columns (degrees, tilt, FRD rates, slot error) from it after the flight.
def raw_fields(rotors: int) -> tuple[str, ...]:
    return (
        (
            "t_s",
            "vehicle",
            "x",
            "y",
            "z",
            "vx",
            "vy",
            "vz",
            "roll_rad",
            "pitch_rad",
            "heading_rad",
            "wx_flu",
            "wy_flu",
            "wz_flu",
        )
        + tuple(f"T{j}" for j in range(1, rotors + 1))
        + ("f_cmd_n", "xd", "yd", "zd")
    )


@functools.lru_cache(maxsize=None)
def raw_struct(rotors: int) -> struct.Struct:
    """The binary record of a vehicle with `rotors` rotors."""
    return struct.Struct("<%dd" % len(raw_fields(rotors)))


def pack_raw(t, vehicle, r, v, euler_ned, w_flu, throttles, f_cmd, r_d) -> bytes:
    return raw_struct(len(throttles)).pack(t, vehicle, *r, *v, *euler_ned, *w_flu, *throttles, f_cmd, *r_d)


# With sensors, a node also logs what it knew: (t, estimated position ENU, the position's
# NEES against the truth), one record a period in vehicle<N>.est.
EST_STRUCT = struct.Struct("<5d")


def pack_est(t: float, r_est, nees: float) -> bytes:
    return EST_STRUCT.pack(t, r_est[0], r_est[1], r_est[2], nees)


def read_est(path: str | Path) -> dict[float, tuple[float, float, float, float]]:
    """t -> (xe, ye, ze, nees) of a node's estimate log (complete records)."""
    data = Path(path).read_bytes()
    recs = EST_STRUCT.iter_unpack(memoryview(data)[: len(data) - len(data) % EST_STRUCT.size])
    return {r[0]: r[1:] for r in recs}


def read_rows(path: str | Path, rotors: int) -> list[tuple]:
    """The complete records of a node's raw log (its vehicle has `rotors` rotors)."""
    raw = raw_struct(rotors)
    data = Path(path).read_bytes()
    return list(raw.iter_unpack(memoryview(data)[: len(data) - len(data) % raw.size]))


def derive(raw: tuple, formation, rotors: int | None = None, leader=None, estimate=None) -> tuple:
    """A trajectory.csv row (columns(rotors)) from a raw record and the scenario's formation
    (controllers/formation.py: its desired(i, t) gives the slot error); throttle columns
    past the vehicle's own rotors are None (empty). `leader`: formation.leader(t) at the
    row's time, when the caller already has it (every vehicle's row of a period shares it).
    `estimate`: the vehicle's estimated position (m ENU), None (empty) without sensors."""
    n = len(raw) - 18  # the vehicle's rotors
    t, vehicle = raw[0], int(raw[1])
    r, v, euler, w = raw[2:5], raw[5:8], raw[8:11], raw[11:14]
    roll, pitch, heading = euler_deg_from_ned(*euler)
    p, q, rr = frames.flu_to_frd(w)
    pad = (None,) * ((rotors or n) - n)
    return (
        t,
        vehicle,
        *r,
        *v,
        roll,
        pitch,
        heading,
        _tilt(euler),
        p,
        q,
        rr,
        *raw[14 : 14 + n],
        *pad,
        raw[14 + n],
        *raw[15 + n : 18 + n],
        math.dist(formation.desired(vehicle, t, leader), r),
        *(estimate if estimate is not None else _NO_ESTIMATE),
    )


# the columns metrics read (sil/runfolder.py), in this order
METRIC_COLUMNS = ("t_s", "vehicle", "x_east_m", "y_north_m", "z_up_m", "tilt_deg", "f_cmd_n", "slot_error_m")


def derive_metric_columns(raw: tuple, formation, leader=None) -> tuple:
    """derive()'s METRIC_COLUMNS alone, computed as derive computes them (`leader` as there)."""
    t, vehicle = raw[0], int(raw[1])
    r = raw[2:5]
    return (t, vehicle, *r, _tilt(raw[8:11]), raw[len(raw) - 4], math.dist(formation.desired(vehicle, t, leader), r))


# |x| below this: x * 1e6 is below 2**52, where a double still has a fraction to round
_ROUNDS_EXACTLY_BELOW = 2.0**52 / 1e6


def round_as_written(values) -> np.ndarray:
    """round(x, 6) of every element (what trajectory.csv's "%.6f" % x reads back as), the
    same bits, for an array of doubles; about 20 times faster than round() one by one.

    x * 1e6 is within half an ulp of the exact product, so where it is more than two ulps
    from a half-integer, rint() picks the integer N that round() does, and N / 1e6 (both
    exact, one correctly rounded division) is the double nearest N * 10**-6, as round()
    gives. NaN (an empty cell) stays NaN, as round() leaves it. The elements too near a
    tie, too large, or infinite take round() itself."""
    a = np.array(values, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):  # past 1.8e302, or inf - inf: they take round() anyway
        p = a * 1e6
        n = np.rint(p)
        out = n / 1e6
        sure = (np.abs(a) < _ROUNDS_EXACTLY_BELOW) & (np.abs(np.abs(p - n) - 0.5) > 2.0 * np.spacing(np.abs(p)))
        sure |= np.isnan(a)  # every row of a flight without sensors has three empty cells
    unsure = np.flatnonzero(~sure)
    if unsure.size:
        flat_in, flat_out = a.reshape(-1), out.reshape(-1)
        flat_out[unsure] = [round(float(x), 6) for x in flat_in[unsure]]
    return out


def _tilt(euler_ned) -> float:
    # the attitude matrix's R[2][2] is cos(phi) cos(theta), computed as euler_ned_to_matrix
    # does (and moved to ENU without arithmetic): the same bits, without the matrix
    return tilt_deg_from_up_z(math.cos(euler_ned[0]) * math.cos(euler_ned[1]))


@functools.lru_cache(maxsize=None)
def _formats(width: int) -> tuple[str, ...]:
    return ("%.6f", "%d") + ("%.6f",) * (width - 2)


@functools.lru_cache(maxsize=None)
def _line_format(width: int) -> str:
    return ",".join(_formats(width)) + "\n"


def format_row(values: tuple) -> str:
    """One CSV line; fixed formatting so that identical flights give identical bytes. An
    empty cell is a throttle the vehicle does not have, or an estimate it did not make."""
    try:
        if values[-1] is None and values[-3] is None:  # no estimate (the truth profile): the common case
            return _line_format(len(values) - 3)[:-1] % values[:-3] + ",,,\n"
        return _line_format(len(values)) % values  # one format for the whole line: the merge's hot path
    except TypeError:  # a None: a rotor this vehicle lacks
        return ",".join("" if v is None else f % v for f, v in zip(_formats(len(values)), values, strict=True)) + "\n"


def written(rows: list[tuple], text: bool = True) -> tuple[str | None, np.ndarray]:
    """What trajectory.csv holds of `rows` (tuples of one length, as derive() or
    derive_metric_columns() give them): the lines format_row() writes, joined (None with
    `text` False), and round_as_written(rows), the cells as they read back (len(rows) x the
    rows' width, or an empty array for no rows; an empty cell is NaN). bridge/_wire.c does both in one pass when it is
    built (the same characters and the same doubles: a test holds them equal); else, and
    for anything it declines, they are done here."""
    if _compiled is not None:
        got = _compiled.csv_rows(rows, text)
        if got is not None:
            lines, values = got
            return lines, np.frombuffer(values, dtype=float).reshape(len(rows), -1)
    lines = "".join([format_row(r) for r in rows]) if text else None
    return lines, round_as_written(rows)


def rotors_of(names) -> int:
    """How many throttle columns a header has (it must be columns(n) for that n)."""
    n = sum(1 for c in names if len(c) > 1 and c[0] == "T" and c[1:].isdigit())
    return n if tuple(names) == columns(n) else -1


def read(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a trajectory.csv as float arrays (a partial last line is ignored)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or rotors_of(rows[0]) < 0:
        raise ValueError(f"{path}: not a trajectory.csv (header differs)")
    names = tuple(rows[0])
    body = [r for r in rows[1:] if len(r) == len(names)]
    data = _floats(body, len(names))
    return {name: data[:, k] for k, name in enumerate(names)}


def _floats(body: list[list[str]], width: int) -> np.ndarray:
    """Rows of CSV cells as floats; an empty cell (a rotor the vehicle lacks) is NaN."""
    if not body:
        return np.zeros((0, width))
    try:
        return np.array(body, dtype=float)
    except ValueError:
        return np.array([[float(c) if c else math.nan for c in row] for row in body])


def read_lines(lines: list[str], rotors: int) -> dict[str, np.ndarray]:
    """Columns of trajectory rows held in memory (format_row lines of columns(rotors), no header)."""
    names = columns(rotors)
    data = None
    text = "".join(lines)
    if lines and ",," not in text and ",\n" not in text:
        # numpy's own parser, the whole text in one go: the same correctly rounded doubles
        # as float() of each cell, in half the time. Rows with an empty cell (a rotor the
        # vehicle lacks) take the cell-by-cell path.
        flat = np.fromstring(text.replace("\n", ","), dtype=float, sep=",")
        if flat.size == len(lines) * len(names):
            data = flat.reshape(len(lines), len(names))
    if data is None:
        data = _floats([ln.rstrip("\n").split(",") for ln in lines], len(names))
    return {name: data[:, k] for k, name in enumerate(names)}


def formation_error(traj: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(t, I_a(t)): the paper's Eq. 32, summed over vehicles, at times every vehicle has."""
    t = traj["t_s"]
    vehicles = np.unique(traj["vehicle"]).astype(int)
    keys = np.round(t * 1e6).astype(np.int64)
    common = None
    for v in vehicles:
        k = set(keys[traj["vehicle"] == v].tolist())
        common = k if common is None else common & k
    times = np.array(sorted(common or ()), dtype=np.int64)
    ia = np.zeros(len(times))
    for v in vehicles:
        sel = traj["vehicle"] == v
        lookup = dict(zip(keys[sel].tolist(), traj["slot_error_m"][sel].tolist(), strict=True))
        ia += np.array([lookup[k] for k in times.tolist()])
    return times / 1e6, ia


def euler_deg_from_ned(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    return (math.degrees(phi), math.degrees(theta), math.degrees(psi) % 360.0)
