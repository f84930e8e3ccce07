"""Control allocation: total thrust and torque to the rotor throttles of any airframe (Eqs. 9-14).

[f; tau] = Gamma fvec   (Eq. 9, rows: thrust, torque about body X, Y, Z in FLU)
fvec     = pinv(Gamma) [f; tau]   (Eq. 12)
T_j      = f_j / kf, clipped to [0, 1]   (Eq. 13)

Gamma is built from the rotor geometry of the vehicle's XML, so it is the paper's Eq. 10
with the arm length l in every arm entry.
"""

from __future__ import annotations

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


class Mixer:
    """Maps (f in N, tau in N m, body FLU) to per-rotor throttles in [0, 1]."""

    def __init__(self, model: VehicleModel):
        self.gamma = gamma_matrix(model)
        # The paper writes (G^T G)^-1 G^T, but G is 4 x n (8 for the X8): G^T G is singular. The
        # Moore-Penrose inverse of a full-row-rank G is G^T (G G^T)^-1, the least-norm
        # solution, which is what Eq. 12 means.
        self.pinv = np.linalg.pinv(self.gamma)
        self._rows = tuple(tuple(float(v) / model.kf_n for v in row) for row in self.pinv)

    def throttles(self, f: float, tau: tuple[float, float, float]) -> tuple[float, ...]:
        """Throttles T_j in [0, 1] that produce thrust f (N) and torque tau (N m, FLU)."""
        t1, t2, t3 = tau
        out = []
        for a, b, c, d in self._rows:
            t = a * f + b * t1 + c * t2 + d * t3
            out.append(0.0 if t < 0.0 else 1.0 if t > 1.0 else t)
        return tuple(out)

    def wrench(self, throttles, kf: float) -> tuple[float, float, float, float]:
        """[f, tau1, tau2, tau3] produced by the given throttles (inverse check)."""
        w = self.gamma @ (np.asarray(throttles, dtype=float) * kf)
        return (float(w[0]), float(w[1]), float(w[2]), float(w[3]))
