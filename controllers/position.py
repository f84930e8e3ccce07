"""The paper's local position control as three position laws (controllers/law.py's interface):
the altitude law (Eqs. 24-25) and the horizontal law (Eqs. 26-28), with three forms of the
damping term:

- `paper`:    Eqs. 25 and 27 to the letter; damping acts on the absolute velocity rdot.
              On a ramp command (the leader moving at lambda) each vehicle lags by
              k4 * lambda / k3. A follower uses the leader's sample as it is.
- `tracking`: the same law with the reference velocity (and acceleration) fed forward,
              damping on (rdot - rdot_d); for a follower rdot_d is the leader's velocity.
              No ramp lag.
- `integral`: `tracking` plus integral action on the position error, with anti-windup:
              the integral term's acceleration is clamped, and an axis integrates only
              while its output is not saturated and its error is inside a band (the
              initial join-up is not a steady force). Rejects a constant force such as
              steady wind.

Gains k1..k4 come from the airframe's control.toml (overshoot and peak time, see
controllers/gains.py); the `[law]` table may override `overshoot` (fraction) and
`peak_time_s` (s), and for `integral` also `ki_ratio`, `max_accel_m_s2` and `band_m`.
All vectors ENU (m, m/s, m/s^2), thrust in N.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from controllers.gains import PositionGains, position_gains
from controllers.law import (
    ZERO,
    Airframe,
    LawParamError,
    Limits,
    Reference,
    StateLaw,
    VehicleState,
    altitude_thrust,
    horizontal_direction,
)

__all__ = ["PaperLaw", "TrackingLaw", "IntegralLaw", "Limits", "altitude_thrust", "horizontal_direction"]


class _Eq24to28(StateLaw):
    """The altitude and horizontal laws with gains from the airframe's specification."""

    defaults = {"overshoot": None, "peak_time_s": None}
    feed_forward = True  # damping on the velocity error, reference acceleration added
    integral = False

    def __init__(self, params: Mapping[str, Any] | None = None, airframe: Airframe | None = None):
        super().__init__(params, airframe)
        if airframe is None:
            raise TypeError(f"{type(self).__name__} needs the airframe it flies")
        spec = {k: dict(v) if isinstance(v, dict) else v for k, v in airframe.spec.items()}
        for key, table in (
            ("overshoot", "position"),
            ("peak_time_s", "position"),
            ("ki_ratio", "integral"),
            ("max_accel_m_s2", "integral"),
            ("band_m", "integral"),
        ):
            value = self.params.get(key)
            if value is not None:
                if table == "integral" and not (value >= 0.0 if key == "ki_ratio" else value > 0.0):
                    raise LawParamError(key, f"must be {'>= 0' if key == 'ki_ratio' else '> 0'}, got {value!r}")
                spec.setdefault(table, {})[key] = value
        try:
            self.gains = position_gains(spec)
        except ValueError as exc:  # from_step_spec names the value
            key = "overshoot" if "overshoot" in str(exc) else "peak_time_s"
            raise LawParamError(key, str(exc).split(" ", 1)[1]) from None
        self.mass, self.g, self.limits = airframe.mass_kg, airframe.g_m_s2, airframe.limits
        self._int = [0.0, 0.0, 0.0]  # integral of the position error, m s

    # The gains and limits may be replaced in flight (a ground station's PARAM_SET): the
    # flat constants thrust() reads are made again whenever either is.
    @property
    def gains(self) -> PositionGains:
        return self._gains

    @gains.setter
    def gains(self, gains: PositionGains) -> None:
        self._gains = gains
        self._flatten()

    @property
    def limits(self) -> Limits:
        return self._limits

    @limits.setter
    def limits(self, limits: Limits) -> None:
        self._limits = limits
        self._flatten()

    def _flatten(self) -> None:
        k, lim = getattr(self, "_gains", None), getattr(self, "_limits", None)
        if k is not None and lim is not None:
            self._flat = (k.k1, k.k2, k.k3, k.k4, lim.f_min_n, lim.f_max_n, math.sin(lim.phi_max_rad))

    @property
    def compiled_form(self) -> bool:
        """True when the controller calls thrust() directly (update() is StateLaw's own) and
        thrust() is this class's own without the integral term: what the compiled cascade
        (controllers/_kernels.c) computes to the bit, from `_flat`, `mass`, `g` and
        `feed_forward`. A subclass that overrides either method flies its own Python."""
        cls = type(self)
        return (
            cls.update is StateLaw.update
            and cls.thrust is _Eq24to28.thrust
            and not self.integral
            and type(self.feed_forward) is bool
        )

    def thrust(self, state: VehicleState, ref: Reference, dt: float) -> tuple[float, tuple[float, float, float]]:
        """Eqs. 24-28 written out on locals (the same operations, in the same order, as
        law.altitude_thrust and law.horizontal_direction): (f N, unit thrust direction ENU)."""
        k1, k2, k3, k4, f_min, f_max, smax = self._flat
        r, rdot, r_d = state.r, state.v, ref.r
        e0, e1, e2 = r[0] - r_d[0], r[1] - r_d[1], r[2] - r_d[2]
        if self.feed_forward:
            rdot_d = ref.v
            ed0, ed1, ed2 = rdot[0] - rdot_d[0], rdot[1] - rdot_d[1], rdot[2] - rdot_d[2]
            a_d = ref.a
        else:
            (ed0, ed1, ed2), a_d = rdot, ZERO
        if self.integral:
            k = self._gains
            cap, ki = k.integral_max_accel, k.ki
            i0, i1, i2 = (max(-cap, min(cap, ki * x)) for x in self._int)
            acc3 = -k1 * e2 - k2 * ed2 - i2
            acc1, acc2 = -k3 * e0 - k4 * ed0 - i0, -k3 * e1 - k4 * ed1 - i1
        else:  # the integral term's 0.0 left out: x - 0.0 is x to the bit
            acc3 = -k1 * e2 - k2 * ed2
            acc1, acc2 = -k3 * e0 - k4 * ed0, -k3 * e1 - k4 * ed1
        if a_d is not ZERO:  # adding +0.0 would turn a -0.0 into 0.0: skipped, the flights stay as they were
            acc3 += a_d[2]
            acc1, acc2 = acc1 + a_d[0], acc2 + a_d[1]
        mass = self.mass
        f = mass / max(state.R[2][2], 1e-3) * (self.g + acc3)  # Eqs. 24-25
        sat_f = True
        if f < f_min:
            f = f_min
        elif f > f_max:
            f = f_max
        else:
            sat_f = False
        a1 = mass / f * acc1  # Eqs. 26-28
        a2 = mass / f * acc2
        norm = math.hypot(a1, a2)
        sat_v = norm > smax
        if sat_v:
            a1, a2 = a1 * smax / norm, a2 * smax / norm
        v = (a1, a2, math.sqrt(max(0.0, 1.0 - a1 * a1 - a2 * a2)))
        if self.integral:
            # Conditional integration: hold the integral of an axis whose output is saturated,
            # or whose error is still large (a formation being formed is not a steady force).
            band = self._gains.integral_band_m
            if not sat_v:
                if abs(e0) < band:
                    self._int[0] += e0 * dt
                if abs(e1) < band:
                    self._int[1] += e1 * dt
            if not sat_f and abs(e2) < band:
                self._int[2] += e2 * dt
        return f, v


class PaperLaw(_Eq24to28):
    """Eqs. 25 and 27 to the letter: damping on the absolute velocity, no feed-forward."""

    feed_forward = False
    carry_forward = False


class TrackingLaw(_Eq24to28):
    """The paper's law with the reference velocity and acceleration fed forward (the default)."""


class IntegralLaw(_Eq24to28):
    """TrackingLaw plus integral action with anti-windup (rejects steady wind)."""

    defaults = {**_Eq24to28.defaults, "ki_ratio": None, "max_accel_m_s2": None, "band_m": None}
    integral = True
