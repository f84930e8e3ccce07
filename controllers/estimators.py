"""The state-estimator interface and its registry: what a vehicle knows of itself (pure code).

With sensors on ([sensors] profile other than "truth"), each control period the
per-vehicle step hands the estimator that period's sensor readings
(controllers/sensors.py `Readings`) and gives the law the estimate it returns, never the
true state. With `truth`, no estimator runs and the law reads the true state, as the
paper's scheme did.

Write one as a class (any class with this constructor and `update` will do):

    from controllers.estimate import Estimate, EstimatorSetup

    class Mine:
        defaults = {"gain": 0.5}                       # its [estimator] keys, with defaults

        def __init__(self, setup: EstimatorSetup, params: dict):
            ...                                        # raise EstimatorError on a bad param

        def update(self, m) -> Estimate:               # m: controllers.sensors.Readings
            ...

and fly it with `[estimator] name = "mymodule:Mine"` (plus its own keys), or register it
under a name in the entry-point group `formation_sil.estimators`.

- `setup` (EstimatorSetup): the vehicle's number, the control rate (Hz), gravity (m/s^2)
  and the SensorSpec the vehicle carries (its noise figures: a filter may tune itself
  from the datasheet values, as a real integrator does).
- `update(m)` is called once per control period, in order, from the first. The readings
  `m` hold the IMU's reading every period and the other sensors' when they are due; a
  reading carries its time of validity (`t_valid`, s) where it is late.
- It returns an `Estimate`: the `VehicleState` the law will see (ENU position, velocity,
  attitude FLU into ENU, FLU body rates), the position's covariance (3x3, m^2, ENU) for
  the consistency metric, and a `Health` for ESTIMATOR_STATUS.
"""

from __future__ import annotations

from typing import Any

from controllers.ekf import Ekf
from controllers.estimate import Estimate, Estimator, EstimatorError, EstimatorSetup, Health
from controllers.plugins import Registry

ENTRY_POINT_GROUP = "formation_sil.estimators"
__all__ = ["Estimate", "Estimator", "EstimatorError", "EstimatorSetup", "Health", "ESTIMATORS", "build", "names"]

ESTIMATORS = Registry("estimator", ENTRY_POINT_GROUP, {"ekf": Ekf}, EstimatorError, "update(m)")
DEFAULT_ESTIMATOR = "ekf"
TRUTH = "truth"  # no estimator: the law reads the true state (the truth profile only)
resolve = ESTIMATORS.resolve


def names() -> tuple[str, ...]:
    """`truth` (no estimator), then the registry's."""
    return (TRUTH,) + ESTIMATORS.names()


def build(spec: str, params: dict[str, Any], setup: EstimatorSetup) -> Estimator:
    """An estimator for one vehicle; a bad parameter is an EstimatorError naming it."""
    cls = resolve(spec)
    try:
        est: Estimator = cls(setup, dict(params))
        return est
    except EstimatorError:
        raise
    except Exception as exc:
        raise EstimatorError(f"[estimator] {spec!r} refused its parameters: {type(exc).__name__}: {exc}") from None
