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
        self.gains = gains
        self.inertia = inertia_kgm2

    def torque(self, r: Mat3, w: Vec3, v_des: Vec3, yaw_des: float) -> Vec3:
        """Torque towards the attitude with thrust axis v_des and heading yaw_des."""
        return self.torque_to(r, w, desired_attitude(v_des, yaw_des))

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
