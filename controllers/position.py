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

from typing import Any, Mapping

from controllers.gains import position_gains
from controllers.law import (
    ZERO,
    Airframe,
    LawInput,
    LawParamError,
    Limits,
    PositionLaw,
    ThrustCommand,
    altitude_thrust,
    horizontal_direction,
)

__all__ = ["PaperLaw", "TrackingLaw", "IntegralLaw", "Limits", "altitude_thrust", "horizontal_direction"]


class _Eq24to28(PositionLaw):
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

    def update(self, inp: LawInput) -> ThrustCommand:
        s, ref = inp.state, inp.ref
        r, rdot, r_d, rdot_d = s.r, s.v, ref.r, ref.v
        k = self.gains
        e = (r[0] - r_d[0], r[1] - r_d[1], r[2] - r_d[2])
        if self.feed_forward:
            ed = (rdot[0] - rdot_d[0], rdot[1] - rdot_d[1], rdot[2] - rdot_d[2])
            a_d = ref.a
        else:
            ed, a_d = rdot, ZERO
        if self.integral:
            cap = k.integral_max_accel
            acc_i = tuple(max(-cap, min(cap, k.ki * x)) for x in self._int)
            acc3 = -k.k1 * e[2] - k.k2 * ed[2] - acc_i[2]
            acc12 = (-k.k3 * e[0] - k.k4 * ed[0] - acc_i[0], -k.k3 * e[1] - k.k4 * ed[1] - acc_i[1])
        else:  # the integral term's 0.0 left out: x - 0.0 is x to the bit
            acc3 = -k.k1 * e[2] - k.k2 * ed[2]
            acc12 = (-k.k3 * e[0] - k.k4 * ed[0], -k.k3 * e[1] - k.k4 * ed[1])
        if a_d is not ZERO:  # adding +0.0 would turn a -0.0 into 0.0: skipped, the flights stay as they were
            acc3 += a_d[2]
            acc12 = (acc12[0] + a_d[0], acc12[1] + a_d[1])
        f, sat_f = altitude_thrust(self.mass, self.g, s.R[2][2], acc3, self.limits)
        v, sat_v = horizontal_direction(self.mass, f, acc12, self.limits)
        if self.integral:
            # Conditional integration: hold the integral of an axis whose output is saturated,
            # or whose error is still large (a formation being formed is not a steady force).
            band, dt = k.integral_band_m, inp.dt
            if not sat_v:
                for axis in (0, 1):
                    if abs(e[axis]) < band:
                        self._int[axis] += e[axis] * dt
            if not sat_f and abs(e[2]) < band:
                self._int[2] += e[2] * dt
        return ThrustCommand(f, v)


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
