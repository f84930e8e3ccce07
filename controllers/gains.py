"""Gains derived from specifications, never typed in.

The paper tunes k1..k4 "for a time response with overshoot Mp ~ 2 % and peak time
tp ~ 2 s". Each loop (Eqs. 25, 27) makes the error obey e'' + kd e' + kp e = 0, a
second-order system with kp = wn^2 and kd = 2 zeta wn, where
    zeta = -ln(Mp) / sqrt(pi^2 + ln(Mp)^2)     (overshoot -> damping)
    wn   = pi / (tp sqrt(1 - zeta^2))          (peak time -> natural frequency)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SecondOrder:
    """A second-order error dynamics: natural frequency (rad/s) and damping ratio."""

    wn: float
    zeta: float

    @property
    def kp(self) -> float:
        """Proportional gain, 1/s^2 (acceleration per metre of error)."""
        return self.wn**2

    @property
    def kd(self) -> float:
        """Derivative gain, 1/s."""
        return 2.0 * self.zeta * self.wn

    @property
    def overshoot(self) -> float:
        return math.exp(-math.pi * self.zeta / math.sqrt(1.0 - self.zeta**2))

    @property
    def peak_time_s(self) -> float:
        return math.pi / (self.wn * math.sqrt(1.0 - self.zeta**2))


def from_step_spec(overshoot: float, peak_time_s: float) -> SecondOrder:
    """Damping and natural frequency giving overshoot (fraction, 0..1) at peak_time_s."""
    if not 0.0 < overshoot < 1.0:
        raise ValueError(f"overshoot must be a fraction in (0, 1), got {overshoot!r}")
    if not peak_time_s > 0.0:
        raise ValueError(f"peak_time_s must be positive, got {peak_time_s!r} s")
    ln = math.log(overshoot)
    zeta = -ln / math.sqrt(math.pi**2 + ln**2)
    return SecondOrder(wn=math.pi / (peak_time_s * math.sqrt(1.0 - zeta**2)), zeta=zeta)


@dataclass(frozen=True)
class PositionGains:
    """k1, k2 (altitude, Eq. 25) and k3, k4 (horizontal, Eq. 27), plus integral gain ki."""

    k1: float  # 1/s^2
    k2: float  # 1/s
    k3: float  # 1/s^2
    k4: float  # 1/s
    ki: float  # 1/s^3, used by the `integral` law only
    integral_max_accel: float  # m/s^2, anti-windup clamp of the integral term
    integral_band_m: float  # m, an axis integrates only while its error is smaller

    def as_dict(self) -> dict[str, float]:
        return {"k1": self.k1, "k2": self.k2, "k3": self.k3, "k4": self.k4, "ki": self.ki}


@dataclass(frozen=True)
class AttitudeGains:
    """Per-axis proportional (N m / rad) and derivative (N m s / rad) gains, body X, Y, Z."""

    kr: tuple[float, float, float]
    kw: tuple[float, float, float]
    roll_pitch: SecondOrder
    yaw: SecondOrder


def position_gains(spec: dict[str, Any]) -> PositionGains:
    """Gains from the [position] and [integral] tables of a vehicle's control.toml."""
    pos = spec["position"]
    loop = from_step_spec(pos["overshoot"], pos["peak_time_s"])
    integ = spec.get("integral", {})
    # Integral gain as a fraction of kp*wn keeps the third pole well below wn, so the
    # step response of the PD design is barely changed while a constant force is rejected.
    ki = integ.get("ki_ratio", 0.25) * loop.kp * loop.wn
    return PositionGains(
        k1=loop.kp,
        k2=loop.kd,
        k3=loop.kp,
        k4=loop.kd,
        ki=ki,
        integral_max_accel=integ.get("max_accel_m_s2", 1.5),
        integral_band_m=integ.get("band_m", 0.25),
    )


def attitude_gains(spec: dict[str, Any], inertia_kgm2: tuple[float, float, float]) -> AttitudeGains:
    """Gains that give each attitude axis the spec's wn and zeta for its moment of inertia."""
    att = spec["attitude"]
    rp = SecondOrder(att["natural_frequency_rad_s"], att["damping"])
    yw = SecondOrder(att["yaw_natural_frequency_rad_s"], att["yaw_damping"])
    loops = (rp, rp, yw)
    return AttitudeGains(
        kr=tuple(i * lp.kp for i, lp in zip(inertia_kgm2, loops, strict=True)),  # type: ignore[arg-type]  # three values, as a tuple comprehension builds them
        kw=tuple(i * lp.kd for i, lp in zip(inertia_kgm2, loops, strict=True)),  # type: ignore[arg-type]  # three values, as a tuple comprehension builds them
        roll_pitch=rp,
        yaw=yw,
    )
