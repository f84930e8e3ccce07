"""What an estimator gives the per-vehicle step (controllers/estimators.py has the interface)."""

from __future__ import annotations

from typing import NamedTuple, Protocol

from bridge.frames import Mat3
from controllers.law import VehicleState
from controllers.plugins import PluginError
from controllers.sensors import Readings, SensorSpec


class EstimatorError(PluginError):
    """An estimator cannot be found, is not one, or refuses its parameters."""


class EstimatorSetup(NamedTuple):
    vehicle: int
    control_rate_hz: float  # Hz: update() is called at this rate
    g_m_s2: float  # m/s^2: the world's gravity
    sensors: SensorSpec  # what the vehicle carries


# ESTIMATOR_STATUS flags (MAVLink ESTIMATOR_STATUS_FLAGS)
ATTITUDE, VELOCITY_HORIZ, VELOCITY_VERT = 1, 2, 4
POS_HORIZ_REL, POS_HORIZ_ABS, POS_VERT_ABS = 8, 16, 32
CONST_POS_MODE, GPS_GLITCH = 128, 1024


class Health(NamedTuple):
    """The filter's health as ESTIMATOR_STATUS reports it. A test ratio is an
    innovation's squared size over its gate (> 1: rejected); accuracies are 1-sigma."""

    flags: int = 0
    vel_ratio: float = 0.0
    pos_horiz_ratio: float = 0.0
    pos_vert_ratio: float = 0.0
    mag_ratio: float = 0.0
    pos_horiz_accuracy_m: float = 0.0
    pos_vert_accuracy_m: float = 0.0


class Estimate(NamedTuple):
    state: VehicleState  # what the law sees
    pos_cov: Mat3  # m^2, ENU: the position's covariance
    health: Health


class Estimator(Protocol):
    def update(self, m: Readings) -> Estimate: ...
