"""trajectory.csv: one row per vehicle per control period, shared by the SIL and the reference.

Columns are named with their frame and unit: position and velocity in the paper's
S_R (ENU: x east, y north, z up); attitude as aviation Euler angles (roll right-wing-down,
pitch nose-up, heading clockwise from north) plus the paper's tilt phi (Eq. 20); body
rates p, q, r in the forward-right-down body frame as JSBSim, X-Plane and MAVLink give
them; throttles T1..T8; the command r_d; the slot error ||r_rd + rho_d - r|| (Eq. 32 term).
"""

from __future__ import annotations

import csv
import math
import struct
from pathlib import Path

import numpy as np

from bridge import frames
from controllers.cascade import tilt_deg  # the same formulas the flight used
from controllers.formation import desired_slot

COLUMNS = (
    "t_s", "vehicle",
    "x_east_m", "y_north_m", "z_up_m",
    "vx_east_m_s", "vy_north_m_s", "vz_up_m_s",
    "roll_deg", "pitch_deg", "heading_deg", "tilt_deg",
    "p_rad_s", "q_rad_s", "r_rad_s",
    "T1", "T2", "T3", "T4", "T5", "T6", "T7", "T8",
    "f_cmd_n",
    "xd_east_m", "yd_north_m", "zd_up_m",
    "slot_error_m",
)
HEADER = ",".join(COLUMNS) + "\n"
_FMT = ["%.6f", "%d"] + ["%.6f"] * (len(COLUMNS) - 2)


# A node's own log while it flies: one fixed-size binary record per control period with
# what it measured and commanded (all doubles), so writing it costs one pack and one write
# and a cut-off log loses at most a partial record. The launcher derives trajectory.csv's
# other columns (degrees, tilt, FRD rates, slot error) from it after the flight.
RAW_FIELDS = ("t_s", "vehicle", "x", "y", "z", "vx", "vy", "vz", "roll_rad", "pitch_rad", "heading_rad",
              "wx_flu", "wy_flu", "wz_flu", "T1", "T2", "T3", "T4", "T5", "T6", "T7", "T8", "f_cmd_n",
              "xd", "yd", "zd")
RAW = struct.Struct("<%dd" % len(RAW_FIELDS))


def pack_raw(t, vehicle, r, v, euler_ned, w_flu, throttles, f_cmd, r_d) -> bytes:
    return RAW.pack(t, vehicle, *r, *v, *euler_ned, *w_flu, *throttles, f_cmd, *r_d)


def read_rows(path: str | Path) -> list[tuple]:
    """The complete records of a node's raw log."""
    data = Path(path).read_bytes()
    return [RAW.unpack_from(data, k * RAW.size) for k in range(len(data) // RAW.size)]


def derive(raw: tuple, spec) -> tuple:
    """A trajectory.csv row (COLUMNS) from a raw record and the scenario's formation spec."""
    t, vehicle = raw[0], int(raw[1])
    r, v, euler, w = raw[2:5], raw[5:8], raw[8:11], raw[11:14]
    roll, pitch, heading = euler_deg_from_ned(*euler)
    tilt = tilt_deg(frames.attitude_ned_to_enu(frames.euler_ned_to_matrix(*euler)))
    p, q, rr = frames.flu_to_frd(w)
    err = math.dist(desired_slot(vehicle, t, spec), r)
    return (t, vehicle, *r, *v, roll, pitch, heading, tilt, p, q, rr, *raw[14:22], raw[22], *raw[23:26], err)


def format_row(values) -> str:
    """One CSV line; fixed formatting so that identical flights give identical bytes."""
    return ",".join(f % v for f, v in zip(_FMT, values)) + "\n"


def read(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a trajectory.csv as float arrays (a partial last line is ignored)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(rows[0]) != COLUMNS:
        raise ValueError(f"{path}: not a trajectory.csv (header differs)")
    body = [r for r in rows[1:] if len(r) == len(COLUMNS)]
    data = np.array(body, dtype=float) if body else np.zeros((0, len(COLUMNS)))
    return {name: data[:, k] for k, name in enumerate(COLUMNS)}


def read_lines(lines: list[str]) -> dict[str, np.ndarray]:
    """Columns of trajectory rows held in memory (format_row lines, no header)."""
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines]) if lines else np.zeros((0, len(COLUMNS)))
    return {name: data[:, k] for k, name in enumerate(COLUMNS)}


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
        lookup = dict(zip(keys[sel].tolist(), traj["slot_error_m"][sel].tolist()))
        ia += np.array([lookup[k] for k in times.tolist()])
    return times / 1e6, ia


def euler_deg_from_ned(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    return (math.degrees(phi), math.degrees(theta), math.degrees(psi) % 360.0)
