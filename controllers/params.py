"""A vehicle's parameters as a ground station sees them: names, values, ranges. Pure code.

Writable, each range-checked (a change takes effect from the next control period):
- POS_K1..POS_K4, POS_KI: the position law's gains (laws that have the paper's gains);
- LIM_PHI_MAX_DEG: the law's tilt limit, deg (laws that keep `limits`);
- FORM_ETA_M, FORM_GAMMA_M: this vehicle's formation spacing; its slot moves to the new
  place over RESHAPE_S (set it on every vehicle to change the fleet's shape);
- GUID_CRUISE_M_S: the speed of gotos and missions.
Read-only: the vehicle number, the law's index, the thrust limits, the attitude loop, the
control rate and the rotor count (they are the airframe's or the scenario's).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

from controllers import registry
from controllers.formation import FormationSpec
from controllers.guidance import MAX_SPEED_M_S

RESHAPE_S = 2.0  # how long a slot takes to move to a new spacing, s


# Each parameter's unit and meaning: docs/ground-station.md's table is rendered from these and
# the ranges VehicleParams gives (python -m analysis.docref); a test holds the names to it.
PARAM_DOCS: dict[str, tuple[str, str]] = {
    "FORM_VEHICLE": ("", "the vehicle's number (1 leads)"),
    "FORM_LAW": ("", "the law's index among the project's own laws (controllers/registry.py); -1 for any other"),
    "POS_K1": ("1/s^2", "the altitude law's position gain (Eq. 25); laws with the paper's gains"),
    "POS_K2": ("1/s", "the altitude law's velocity gain (Eq. 25)"),
    "POS_K3": ("1/s^2", "the horizontal law's position gain (Eq. 27)"),
    "POS_K4": ("1/s", "the horizontal law's velocity gain (Eq. 27)"),
    "POS_KI": ("1/s^3", "the integral gain (the `integral` law)"),
    "LIM_F_MIN_N": ("N", "the least total thrust the law commands"),
    "LIM_F_MAX_N": ("N", "the most total thrust the law commands"),
    "LIM_PHI_MAX_DEG": ("deg", "the law's tilt limit (writable for laws that keep `limits`)"),
    "ATT_WN": ("rad/s", "the attitude loop's natural frequency (roll and pitch)"),
    "ATT_ZETA": ("", "the attitude loop's damping"),
    "ATT_YAW_WN": ("rad/s", "the yaw loop's natural frequency"),
    "CTRL_RATE_HZ": ("Hz", "the control rate"),
    "AIRFRAME_ROTORS": ("", "the airframe's rotor count"),
    "FORM_ETA_M": (
        "m",
        "this vehicle's longitudinal spacing: its slot moves over 2 s (set it on every vehicle to "
        "change the fleet's shape)",
    ),
    "FORM_GAMMA_M": ("m", "this vehicle's lateral spacing, likewise"),
    "GUID_CRUISE_M_S": ("m/s", "goto and mission speed"),
}


class ParamRefused(ValueError):
    """A parameter that was not changed; str() is the reason."""


class Param:
    def __init__(
        self,
        get: Callable[[], float],
        put: Callable[[float], None] | None = None,
        lo: float = -math.inf,
        hi: float = math.inf,
    ):
        self.get, self.put, self.lo, self.hi = get, put, lo, hi


class VehicleParams:
    """The parameters of one vehicle's step (controllers/step.py)."""

    def __init__(self, step: Any):  # a controllers.step.VehicleStep (which imports this module)
        self.step = step
        law, cascade, model = step.cascade.law, step.cascade, step.model
        att = model.spec["attitude"]
        lim = cascade.airframe.limits
        t: dict[str, Param] = {
            "FORM_VEHICLE": Param(lambda: step.i),
            "FORM_LAW": Param(lambda: registry.builtin_index(step.law_name)),
        }
        if getattr(law, "gains", None) is not None:
            for key, lo, hi in (
                ("k1", 0.0, 100.0),
                ("k2", 0.0, 100.0),
                ("k3", 0.0, 100.0),
                ("k4", 0.0, 100.0),
                ("ki", 0.0, 100.0),
            ):
                t[f"POS_{key.upper()}"] = self._gain_param(key, lo, hi)
        t["LIM_F_MIN_N"] = Param(lambda: lim.f_min_n)
        t["LIM_F_MAX_N"] = Param(lambda: lim.f_max_n)
        if getattr(law, "limits", None) is not None:
            t["LIM_PHI_MAX_DEG"] = Param(lambda: math.degrees(law.limits.phi_max_rad), self._tilt, 5.0, 60.0)
        else:
            t["LIM_PHI_MAX_DEG"] = Param(lambda: math.degrees(lim.phi_max_rad))
        t.update(
            {
                "ATT_WN": Param(lambda: att["natural_frequency_rad_s"]),
                "ATT_ZETA": Param(lambda: att["damping"]),
                "ATT_YAW_WN": Param(lambda: att["yaw_natural_frequency_rad_s"]),
                "CTRL_RATE_HZ": Param(lambda: step.rate),
                "AIRFRAME_ROTORS": Param(lambda: len(model.rotors)),
                "FORM_ETA_M": Param(lambda: step.spec.eta_m, lambda v: self._spacing("eta_m", v), 0.5, 50.0),
                "FORM_GAMMA_M": Param(lambda: step.spec.gamma_m, lambda v: self._spacing("gamma_m", v), 0.5, 50.0),
                "GUID_CRUISE_M_S": Param(lambda: step.guidance.cruise, self._cruise, 0.1, MAX_SPEED_M_S),
            }
        )
        self.table = t
        self.names = list(t)
        self._t = 0.0

    def value(self, name: str) -> float:
        return float(self.table[name].get())

    def set(self, t: float, name: str, value: float) -> float:
        """Set a parameter at time t (s); the value now in force, or ParamRefused."""
        p = self.table.get(name)
        if p is None:
            raise ParamRefused(f"V{self.step.i} has no parameter {name}")
        if p.put is None:
            raise ParamRefused(f"V{self.step.i} {name} is read-only")
        if not math.isfinite(value):
            raise ParamRefused(f"V{self.step.i} {name} must be finite, got {value}")
        if not p.lo <= value <= p.hi:
            raise ParamRefused(f"V{self.step.i} {name} must be in [{p.lo:g}, {p.hi:g}], got {value:g}")
        old = self.value(name)
        self._t = t
        p.put(float(value))
        now = self.value(name)
        self.step.record({"t_s": round(t, 6), "event": "param", "name": name, "old": old, "value": now})
        return now

    def _gain_param(self, key: str, lo: float, hi: float) -> Param:
        """The law's gain `key` as a parameter (a function of its own, so each binds its key)."""
        law = self.step.cascade.law
        return Param(lambda: float(getattr(law.gains, key)), lambda v: self._gain(key, v), lo, hi)

    def _gain(self, key: str, v: float) -> None:
        law = self.step.cascade.law
        law.gains = dataclasses.replace(law.gains, **{key: v})

    def _tilt(self, deg: float) -> None:
        law = self.step.cascade.law
        law.limits = dataclasses.replace(law.limits, phi_max_rad=math.radians(deg))

    def _spacing(self, key: str, v: float) -> None:
        spec: FormationSpec = dataclasses.replace(self.step.spec, **{key: v})
        self.step.reshape(self._t, RESHAPE_S, spec)

    def _cruise(self, v: float) -> None:
        self.step.guidance.cruise = v
