"""Crash detection: a vehicle upside down, or one that hits the ground too fast. Pure code.

A vehicle has crashed when its body's up axis passes the horizontal (tilt over 90 deg), or
when it is on the ground (lower than `ground_m`, m above the ground) while coming down
faster than `impact_m_s`. The first crash of a vehicle is its event; a crashed vehicle
flies on in the simulation (the physics decide what follows), but the flight has failed.
"""

from __future__ import annotations

import math
from typing import Any

from bridge.frames import Mat3, Vec3

TILT_DEG = 90.0
IMPACT_M_S = 1.0
GROUND_M = 0.3  # below this height above the ground a vehicle is on it (its CG rests at about 0.2 m)


class CrashWatch:
    def __init__(
        self, vehicle: int, tilt_deg: float = TILT_DEG, impact_m_s: float = IMPACT_M_S, ground_m: float = GROUND_M
    ):
        self.i = vehicle
        self.cos_tilt = math.cos(math.radians(tilt_deg))
        self.impact, self.ground = impact_m_s, ground_m
        self.crash: dict[str, Any] | None = None

    def check(self, t: float, height_m: float, v: Vec3, R: Mat3) -> dict[str, Any] | None:
        """The crash event if this state (t s, height above the ground m, velocity m/s ENU,
        attitude FLU into ENU) is the vehicle's first crash; else None."""
        if self.crash is not None:
            return None
        why = None
        if R[2][2] < self.cos_tilt:
            why = f"tilt {math.degrees(math.acos(max(-1.0, min(1.0, R[2][2])))):.0f} deg, past {math.degrees(math.acos(self.cos_tilt)):.0f}"
        elif height_m < self.ground and -v[2] > self.impact:
            why = f"hit the ground at {-v[2]:.2f} m/s, faster than {self.impact:g} m/s"
        if why is None:
            return None
        self.crash = {"t_s": round(t, 6), "event": "crash", "why": why}
        return self.crash
