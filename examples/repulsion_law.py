"""An example position law written only against the documented interface (controllers/law.py):
tracking of the reference plus repulsion from the vehicles this one hears.

    python -m bridge.launch --law examples.repulsion_law:RepulsiveTracking

Each period it asks for the acceleration

    a = a_ref - kp (r - r_ref) - kd (v - v_ref) + sum over heard vehicles j of
        gain (R - d_j) / d_j (r - r_j)        for d_j = |r - r_j| < R

with r_j the heard vehicle's sample carried forward to now by its velocity. In the paper's
triangle the followers hear the leader: vehicle 2 starts 2 m behind it, inside the 2.5 m
radius, and is pushed off while it joins; in the formation (3.0 m from the leader) the
term is zero and the law is a plain PD tracker.
"""

from __future__ import annotations

import math
from pathlib import Path

from controllers.law import Acceleration, LawParamError, PositionLaw

SPEC = "examples.repulsion_law:RepulsiveTracking"


class RepulsiveTracking(PositionLaw):
    defaults = {
        "kp": 6.29,  # 1/s^2, position gain (the paper's wn^2 for 2 % overshoot, 2 s peak time)
        "kd": 3.91,  # 1/s, velocity gain (2 zeta wn)
        "gain": 2.0,  # 1/s^2, repulsion per metre inside the radius
        "radius_m": 2.5,  # m, vehicles closer than this push each other apart
    }

    def __init__(self, params=None, airframe=None):
        super().__init__(params, airframe)
        for key in ("kp", "kd", "radius_m"):
            if not self.params[key] > 0:
                raise LawParamError(key, f"must be > 0, got {self.params[key]!r}")
        if self.params["gain"] < 0:
            raise LawParamError("gain", f"must be >= 0, got {self.params['gain']!r}")

    def update(self, inp):
        r, v = inp.state.r, inp.state.v
        ref = inp.ref
        kp, kd, gain, radius = (self.params[k] for k in ("kp", "kd", "gain", "radius_m"))
        a = [ref.a[i] - kp * (r[i] - ref.r[i]) - kd * (v[i] - ref.v[i]) for i in range(3)]
        for other in inp.heard:
            age = inp.t - other.t_s
            d = [r[i] - (other.r[i] + other.v[i] * age) for i in range(3)]
            dist = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            if 1e-6 < dist < radius:
                push = gain * (radius - dist) / dist
                a = [a[i] + push * d[i] for i in range(3)]
        return Acceleration((a[0], a[1], a[2]))


def run(out: str | Path, sil: bool = True, duration_s: float = 20.0) -> dict:
    """Fly the paper's triangle with this law, through the SIL (sil=True, the real launcher:
    processes, UDP, MAVLink) or the analytical reference model; returns the metrics.

    The fleet's nodes import this module by name, so the folder holding `examples/` (the
    repository) must be the working directory or on PYTHONPATH."""
    if sil:
        from sil import launch

        res = launch.run(law=SPEC, duration_s=duration_s, out=Path(out), plots=False)
        if res.returncode:
            raise RuntimeError(f"the flight failed: {res.error}")
        return res.metrics
    from analysis import reference

    return reference.run(out, law=SPEC, duration_s=duration_s)


if __name__ == "__main__":
    import sys

    m = run(sys.argv[1] if len(sys.argv) > 1 else "runs/example-repulsion")
    print(
        f"steady error {m['steady_error_m']:.4f} m, settle time {m['settle_time_s']} s, "
        f"max tilt {m['max_tilt_deg']:.1f} deg"
    )
