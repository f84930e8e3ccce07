"""Attitude inner loop: a geometric PD on SO(3) (Lee, Leok and McClamroch, 2010).

The paper gives no attitude controller. This one turns the thrust direction v of Eq. 28
(a unit vector in ENU) and a yaw command into body torques:

    R_d   = [b1_d, b2_d, v]   with b1_d the yaw direction projected normal to v
    e_R   = 1/2 vee(R_d^T R - R^T R_d)
    tau   = -K_R e_R - K_w w + w x (I w)

Each axis then behaves as I e'' + K_w e' + K_R e = 0 for small errors; K_R and K_w come
from controllers/gains.py (roll/pitch wn = 12 rad/s, zeta = 1, critically damped so the actual tilt does not
overrun the commanded phi_max; yaw wn = 4 rad/s), about
5 times faster than the position loop (wn = 2.5 rad/s), which can thus treat v as
achieved.
"""

from __future__ import annotations

import math

from bridge.frames import Mat3, Vec3
from controllers.gains import AttitudeGains


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(a: Vec3) -> Vec3:
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] / n, a[1] / n, a[2] / n)


def desired_attitude(v: Vec3, yaw: float) -> Mat3:
    """R_d (FLU into ENU) whose Z axis is v and whose X axis points along yaw (rad from east)."""
    b3 = _unit(v)
    b1c = (math.cos(yaw), math.sin(yaw), 0.0)
    b2 = _cross(b3, b1c)
    if b2[0] * b2[0] + b2[1] * b2[1] + b2[2] * b2[2] < 1e-12:
        b2 = _cross(b3, (1.0, 0.0, 0.0))  # v along the yaw direction: any b1 will do
    b2 = _unit(b2)
    b1 = _cross(b2, b3)
    return ((b1[0], b2[0], b3[0]), (b1[1], b2[1], b3[1]), (b1[2], b2[2], b3[2]))


def attitude_error(r: Mat3, rd: Mat3) -> Vec3:
    """e_R = 1/2 vee(R_d^T R - R^T R_d), body frame, rad for small angles."""

    def m(i: int, j: int) -> float:  # (R_d^T R)[i][j]; only the off-diagonal ones are needed
        return rd[0][i] * r[0][j] + rd[1][i] * r[1][j] + rd[2][i] * r[2][j]

    return (0.5 * (m(2, 1) - m(1, 2)), 0.5 * (m(0, 2) - m(2, 0)), 0.5 * (m(1, 0) - m(0, 1)))


class AttitudeController:
    """Body torque (N m, FLU) from attitude R (FLU into ENU), rate w (rad/s, FLU), v and yaw."""

    def __init__(self, gains: AttitudeGains, inertia_kgm2: tuple[float, float, float]):
        self._gains, self._inertia = gains, inertia_kgm2
        self._flatten()

    # The gains and inertia may be replaced: the flat constants the compiled cascade reads
    # (controllers/_kernels.c: kr, kw, inertia) are made again whenever either is.
    @property
    def gains(self) -> AttitudeGains:
        return self._gains

    @gains.setter
    def gains(self, gains: AttitudeGains) -> None:
        self._gains = gains
        self._flatten()

    @property
    def inertia(self) -> tuple[float, float, float]:
        return self._inertia

    @inertia.setter
    def inertia(self, inertia_kgm2: tuple[float, float, float]) -> None:
        self._inertia = inertia_kgm2
        self._flatten()

    def _flatten(self) -> None:
        self.flat = (*self._gains.kr, *self._gains.kw, *self._inertia)

    def torque(self, r: Mat3, w: Vec3, v_des: Vec3, yaw_des: float) -> Vec3:
        """Torque towards the attitude with thrust axis v_des and heading yaw_des:
        torque_to(r, w, desired_attitude(v_des, yaw_des)) in one body, to the bit (the
        per-vehicle step's hot path: the same operations in the same order, without the
        intermediate matrix and calls)."""
        x, y, z = v_des
        n = math.sqrt(x * x + y * y + z * z)
        b3x, b3y, b3z = x / n, y / n, z / n
        cy, sy = math.cos(yaw_des), math.sin(yaw_des)
        # b2 = b3 x (cos yaw, sin yaw, 0)
        b2x, b2y, b2z = b3y * 0.0 - b3z * sy, b3z * cy - b3x * 0.0, b3x * sy - b3y * cy
        if b2x * b2x + b2y * b2y + b2z * b2z < 1e-12:
            return self.torque_to(r, w, desired_attitude(v_des, yaw_des))
        n = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
        b2x, b2y, b2z = b2x / n, b2y / n, b2z / n
        b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
        # R_d's columns are b1, b2, b3: rd[k][0] = b1[k], rd[k][1] = b2[k], rd[k][2] = b3[k]
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r
        m21 = b3x * r01 + b3y * r11 + b3z * r21
        m12 = b2x * r02 + b2y * r12 + b2z * r22
        m02 = b1x * r02 + b1y * r12 + b1z * r22
        m20 = b3x * r00 + b3y * r10 + b3z * r20
        m10 = b2x * r00 + b2y * r10 + b2z * r20
        m01 = b1x * r01 + b1y * r11 + b1z * r21
        e0, e1, e2 = 0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01)
        kr, kw, i = self.gains.kr, self.gains.kw, self.inertia
        w0, w1, w2 = w
        iw0, iw1, iw2 = i[0] * w0, i[1] * w1, i[2] * w2
        return (
            -kr[0] * e0 - kw[0] * w0 + (w1 * iw2 - w2 * iw1),
            -kr[1] * e1 - kw[1] * w1 + (w2 * iw0 - w0 * iw2),
            -kr[2] * e2 - kw[2] * w2 + (w0 * iw1 - w1 * iw0),
        )

    def torque_to(self, r: Mat3, w: Vec3, rd: Mat3) -> Vec3:
        """Torque towards the attitude R_d (FLU into ENU)."""
        e = attitude_error(r, rd)
        kr, kw, i = self.gains.kr, self.gains.kw, self.inertia
        iw = (i[0] * w[0], i[1] * w[1], i[2] * w[2])
        gyro = _cross(w, iw)
        return (
            -kr[0] * e[0] - kw[0] * w[0] + gyro[0],
            -kr[1] * e[1] - kw[1] * w[1] + gyro[1],
            -kr[2] * e[2] - kw[2] * w[2] + gyro[2],
        )
