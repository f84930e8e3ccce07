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


# A node's own log while it flies: one fixed-size binary record per row (all doubles), so
# writing a row costs one pack and one write, and a cut-off log loses at most a partial
# record. The launcher formats trajectory.csv from them after the flight.
ROW = struct.Struct("<%dd" % len(COLUMNS))


def pack_row(values) -> bytes:
    return ROW.pack(*values)


def read_rows(path: str | Path) -> list[tuple]:
    """The complete records of a node's row log."""
    data = Path(path).read_bytes()
    n = len(data) // ROW.size
    return [ROW.unpack_from(data, k * ROW.size) for k in range(n)]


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
