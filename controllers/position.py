"""The paper's local position control: altitude law (Eqs. 24-25), horizontal law (Eqs. 26-28).

Three forms of the damping term, selected by `law`:
- "paper":    Eqs. 25 and 27 to the letter; damping acts on the absolute velocity rdot.
              On a ramp command (the leader moving at lambda) each vehicle lags by
              k4 * lambda / k3.
- "tracking": the same law with the reference velocity fed forward, damping on
              (rdot - rdot_d); for a follower rdot_d is the leader's velocity. No ramp lag.
- "integral": "tracking" plus integral action on the position error, with anti-windup:
              the integral term's acceleration is clamped, and an axis integrates only
              while its output is not saturated and its error is inside a band (the
              initial join-up is not a steady force). Rejects a constant force such as
              steady wind.

All vectors ENU (m, m/s), thrust in N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bridge.frames import Vec3
from controllers.gains import PositionGains

LAWS = ("paper", "tracking", "integral")


@dataclass(frozen=True)
class Limits:
    f_min_n: float
    f_max_n: float
    phi_max_rad: float

    def __post_init__(self):
        if not 0.0 <= self.f_min_n < self.f_max_n:
            raise ValueError(f"need 0 <= f_min < f_max, got f_min={self.f_min_n} N, f_max={self.f_max_n} N")
        if not 0.0 < self.phi_max_rad < math.pi / 2:
            raise ValueError(f"phi_max must be in (0, 90) deg, got {math.degrees(self.phi_max_rad)} deg")

    @classmethod
    def from_spec(cls, spec: dict) -> "Limits":
        pos = spec["position"]
        return cls(pos["f_min_n"], pos["f_max_n"], math.radians(pos["phi_max_deg"]))


def altitude_thrust(mass: float, g: float, v3: float, accel_cmd: float, limits: Limits) -> tuple[float, bool]:
    """Eq. 24-25: f = sat(m / v3 * (g + accel_cmd)), accel_cmd = -k1 e3 - k2 e3' (m/s^2).

    Returns (f in N, saturated?).
    """
    alpha3 = mass / max(v3, 1e-3) * (g + accel_cmd)
    if alpha3 < limits.f_min_n:
        return limits.f_min_n, True
    if alpha3 > limits.f_max_n:
        return limits.f_max_n, True
    return alpha3, False


def horizontal_direction(mass: float, f: float, accel_cmd: tuple[float, float], limits: Limits) -> tuple[Vec3, bool]:
    """Eqs. 26-28: v12 = sat(m / f * accel_cmd, sin(phi_max)); v = (v12, sqrt(1 - |v12|^2)).

    accel_cmd = -(k3 e12 + k4 e12') in m/s^2. Returns (unit thrust direction v, saturated?).
    """
    a1 = mass / f * accel_cmd[0]
    a2 = mass / f * accel_cmd[1]
    norm = math.hypot(a1, a2)
    smax = math.sin(limits.phi_max_rad)
    saturated = norm > smax
    if saturated:
        a1, a2 = a1 * smax / norm, a2 * smax / norm
    return (a1, a2, math.sqrt(max(0.0, 1.0 - a1 * a1 - a2 * a2))), saturated


class PositionController:
    """State (r, rdot, current v3) and command (r_d, rdot_d) in, (f, v) out."""

    def __init__(self, gains: PositionGains, limits: Limits, mass_kg: float, g_m_s2: float, law: str = "tracking"):
        if law not in LAWS:
            raise ValueError(f"law must be one of {', '.join(LAWS)}; got {law!r}")
        self.gains, self.limits, self.mass, self.g, self.law = gains, limits, mass_kg, g_m_s2, law
        self._int = [0.0, 0.0, 0.0]  # integral of the position error, m s

    def reset(self) -> None:
        self._int = [0.0, 0.0, 0.0]

    def update(self, r: Vec3, rdot: Vec3, v3: float, r_d: Vec3, rdot_d: Vec3, dt: float) -> tuple[float, Vec3]:
        """Total thrust f (N) and thrust direction v (unit, ENU) for one control period dt (s)."""
        k = self.gains
        e = (r[0] - r_d[0], r[1] - r_d[1], r[2] - r_d[2])
        if self.law == "paper":
            ed = rdot
        else:
            ed = (rdot[0] - rdot_d[0], rdot[1] - rdot_d[1], rdot[2] - rdot_d[2])
        acc_i = (0.0, 0.0, 0.0)
        if self.law == "integral":
            cap = k.integral_max_accel
            acc_i = tuple(max(-cap, min(cap, k.ki * s)) for s in self._int)
        acc3 = -k.k1 * e[2] - k.k2 * ed[2] - acc_i[2]
        f, sat_f = altitude_thrust(self.mass, self.g, v3, acc3, self.limits)
        acc12 = (-k.k3 * e[0] - k.k4 * ed[0] - acc_i[0], -k.k3 * e[1] - k.k4 * ed[1] - acc_i[1])
        v, sat_v = horizontal_direction(self.mass, f, acc12, self.limits)
        if self.law == "integral":
            # Conditional integration: hold the integral of an axis whose output is saturated,
            # or whose error is still large (a formation being formed is not a steady force).
            band = k.integral_band_m
            if not sat_v:
                for axis in (0, 1):
                    if abs(e[axis]) < band:
                        self._int[axis] += e[axis] * dt
            if not sat_f and abs(e[2]) < band:
                self._int[2] += e[2] * dt
        return f, v
