"""Point-to-point moves for commanded flight (goto, hold, land, mission legs), pure code.

A Move starts from the reference's position, velocity and acceleration at t0 and comes to
rest at a target along a quintic (minimum-jerk) polynomial per axis, so the reference stays
continuous in position, velocity and acceleration. Its duration is the longest of: a
minimum (1 s), the time at which its peak speed is `speed_m_s` (15 d / 8 v for a move from
rest), the time at which its peak acceleration is `accel_m_s2` (sqrt(5.77 d / a)) and the
time to brake from the speed it starts with (2 |v0| / a). ENU metres and seconds.
"""

from __future__ import annotations

import math
from typing import cast

from bridge.frames import Vec3
from controllers.law import ZERO, Reference

MIN_MOVE_S = 1.0
_PEAK_ACCEL = 10.0 / math.sqrt(3.0)  # the smootherstep's peak |x''| T^2 / d


class Move:
    """From (p0, v0, a0) at t0 to rest at p1; `sample(t)` gives the reference at t (s),
    at rest at p1 from `end_s` on. Yaw (rad, ENU) is held at `yaw`."""

    def __init__(
        self, t0: float, p0: Vec3, v0: Vec3, a0: Vec3, p1: Vec3, speed_m_s: float, accel_m_s2: float, yaw: float = 0.0
    ):
        if not (speed_m_s > 0 and accel_m_s2 > 0):
            raise ValueError(f"a move needs a positive speed and acceleration, got {speed_m_s} m/s, {accel_m_s2} m/s^2")
        d = math.dist(p0, p1)
        T = max(
            MIN_MOVE_S,
            15.0 * d / (8.0 * speed_m_s),
            math.sqrt(_PEAK_ACCEL * d / accel_m_s2),
            2.0 * math.sqrt(sum(x * x for x in v0)) / accel_m_s2,
        )
        self.t0, self.T, self.end_s = t0, T, t0 + T
        self.p1, self.yaw = cast(Vec3, tuple(p1)), yaw
        self._c = [_quintic(p0[k], v0[k], a0[k], p1[k], T) for k in range(3)]

    def sample(self, t: float) -> Reference:
        if t >= self.end_s:
            return Reference(self.p1, ZERO, ZERO, self.yaw)
        u = max(0.0, t - self.t0)
        r, v, a = [], [], []
        for c0, c1, c2, c3, c4, c5 in self._c:
            r.append(c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5)))))
            v.append(c1 + u * (2 * c2 + u * (3 * c3 + u * (4 * c4 + u * 5 * c5))))
            a.append(2 * c2 + u * (6 * c3 + u * (12 * c4 + u * 20 * c5)))
        return Reference(cast(Vec3, tuple(r)), cast(Vec3, tuple(v)), cast(Vec3, tuple(a)), self.yaw)


class Still:
    """At rest at a point: a held reference."""

    def __init__(self, p: Vec3, yaw: float = 0.0):
        self.p1, self.yaw, self.end_s = cast(Vec3, tuple(p)), yaw, -math.inf

    def sample(self, t: float) -> Reference:
        return Reference(self.p1, ZERO, ZERO, self.yaw)


def stopping_point(p: Vec3, v: Vec3, accel_m_s2: float) -> Vec3:
    """Where a reference moving at v comes to rest braking at about accel (m, ENU)."""
    speed = math.sqrt(sum(x * x for x in v))
    if speed == 0.0:
        return tuple(p)  # type: ignore[return-value]  # three values, as a tuple comprehension builds them
    T = 2.0 * speed / accel_m_s2
    return tuple(p[k] + v[k] * T / 2.0 for k in range(3))  # type: ignore[return-value]  # three values, as a tuple comprehension builds them


def _quintic(p0: float, v0: float, a0: float, p1: float, T: float) -> tuple[float, ...]:
    """Coefficients of x(u) = sum c_k u^k with x(0) = p0, x'(0) = v0, x''(0) = a0 and
    x(T) = p1, x'(T) = x''(T) = 0."""
    d = p1 - p0
    c3 = (20 * d - 12 * v0 * T - 3 * a0 * T * T) / (2 * T**3)
    c4 = (-30 * d + 16 * v0 * T + 3 * a0 * T * T) / (2 * T**4)
    c5 = (12 * d - 6 * v0 * T - a0 * T * T) / (2 * T**5)
    return (p0, v0, a0 / 2.0, c3, c4, c5)
