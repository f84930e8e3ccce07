"""Control allocation: total thrust and torque to the rotor throttles of any airframe (Eqs. 9-14).

[f; tau] = Gamma fvec   (Eq. 9, rows: thrust, torque about body X, Y, Z in FLU)
fvec     = pinv(Gamma) [f; tau]   (Eq. 12)
T_j      = f_j / kf, clipped to [0, 1]   (Eq. 13)

Gamma is built from the rotor geometry of the vehicle's XML, so it is the paper's Eq. 10
with the arm length l in every arm entry.
"""

from __future__ import annotations

import struct
from typing import Any, Callable, Sequence

import numpy as np

from aircraft.model import VehicleModel


def gamma_matrix(model: VehicleModel) -> np.ndarray:
    """The 4 x n allocation matrix: column j maps rotor j's thrust (N) to [f, tau1, tau2, tau3]."""
    kappa = model.ktau_nm / model.kf_n
    cols = []
    for r in model.rotors:
        x, y, _ = r.position_m
        # Thrust along +Z_B at (x, y): torque r x F = (y f, -x f, 0); reaction torque spin*kappa*f.
        cols.append((1.0, y, -x, r.spin * kappa))
    return np.array(cols, dtype=float).T


def _unrolled(rows: Sequence[Sequence[float]]) -> Callable[..., tuple[tuple[float, ...], bool]]:
    """(f, tau1, tau2, tau3) -> (throttles clipped to [0, 1], was any clipped?) for these rows
    of pinv(Gamma) / kf, written out with the rows' numbers in the code: the allocation runs
    every period of every vehicle, and a loop over the rows costs about twice the arithmetic.
    Each throttle is a * f + b * tau1 + c * tau2 + d * tau3, left to right, as a loop would
    compute it (repr() gives each float back exactly)."""
    lines = ["def solve(f, t1, t2, t3):", "    clipped = False"]
    for j, (a, b, c, d) in enumerate(rows):
        lines += [
            f"    u{j} = ({a!r}) * f + ({b!r}) * t1 + ({c!r}) * t2 + ({d!r}) * t3",
            f"    if u{j} < 0.0:",
            f"        u{j} = 0.0",
            "        clipped = True",
            f"    elif u{j} > 1.0:",
            f"        u{j} = 1.0",
            "        clipped = True",
        ]
    lines.append("    return (" + "".join(f"u{j}, " for j in range(len(rows))) + "), clipped")
    space: dict[str, Any] = {}
    exec("\n".join(lines), space)  # noqa: S102  # code made from numbers only, above
    solve: Callable[..., tuple[tuple[float, ...], bool]] = space["solve"]
    return solve


class AllocationError(ValueError):
    """The rotors left cannot produce thrust and torque about all three axes independently."""


class Mixer:
    """Maps (f in N, tau in N m, body FLU) to per-rotor throttles in [0, 1], over all the
    airframe's rotors or all but the failed ones (`without`, 1-based rotor numbers)."""

    def __init__(self, model: VehicleModel, without: frozenset[int] | set[int] = frozenset()):
        self.model = model
        self.without = frozenset(without)
        full = gamma_matrix(model)
        self.gamma = full.copy()
        for j in self.without:
            if not 1 <= j <= full.shape[1]:
                raise ValueError(f"{model.name} has rotors 1 to {full.shape[1]}, not {j}")
            self.gamma[:, j - 1] = 0.0  # a failed rotor's column: it produces nothing
        if np.linalg.matrix_rank(self.gamma) < 4:
            raise AllocationError(
                f"{model.name} without rotor(s) {', '.join(map(str, sorted(self.without)))} "
                f"has {full.shape[1] - len(self.without)} rotors that cannot set thrust and "
                "three torques independently"
            )
        # The paper writes (G^T G)^-1 G^T, but G is 4 x n (8 for the X8): G^T G is singular. The
        # Moore-Penrose inverse of a full-row-rank G is G^T (G G^T)^-1, the least-norm
        # solution, which is what Eq. 12 means. A zeroed column gets a zero row: that rotor
        # is commanded nothing and the others share its work.
        self.pinv = np.linalg.pinv(self.gamma)
        for j in self.without:
            self.pinv[j - 1, :] = 0.0  # exactly nothing, not pinv's round-off of it
        self._rows = tuple(tuple(float(v) / model.kf_n for v in row) for row in self.pinv)
        self._cols = tuple(tuple(float(v) * model.kf_n for v in col) for col in full.T)  # wrench per unit throttle
        self._solve = _unrolled(self._rows)
        # the rows, then the columns, as native doubles: what the compiled cascade reads
        self.packed = struct.pack(f"={8 * len(self._rows)}d", *(x for rc in self._rows + self._cols for x in rc))
        self.sent: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # [f, tau] of the last throttles
        self.last: tuple[float, ...] = (0.0,) * full.shape[1]  # the last throttles

    def throttles(self, f: float, tau: tuple[float, float, float]) -> tuple[float, ...]:
        """Throttles T_j in [0, 1] that produce thrust f (N) and torque tau (N m, FLU)."""
        t1, t2, t3 = tau
        got, clipped = self._solve(f, t1, t2, t3)
        self.last = got
        # What the rotors are asked for: exactly [f, tau] unless a throttle was clipped.
        self.sent = self.wrench_of(got) if clipped else (f, t1, t2, t3)
        return got

    def wrench_of(self, throttles: Sequence[float]) -> tuple[float, float, float, float]:
        """[f N, tau1, tau2, tau3 N m] that these throttles give with every rotor working."""
        w0 = w1 = w2 = w3 = 0.0
        for (a, b, c, d), t in zip(self._cols, throttles, strict=True):
            w0 += a * t
            w1 += b * t
            w2 += c * t
            w3 += d * t
        return (w0, w1, w2, w3)

    def wrench(self, throttles: Sequence[float], kf: float) -> tuple[float, float, float, float]:
        """[f, tau1, tau2, tau3] produced by the given throttles (inverse check)."""
        w = self.gamma @ (np.asarray(throttles, dtype=float) * kf)
        return (float(w[0]), float(w[1]), float(w[2]), float(w[3]))
