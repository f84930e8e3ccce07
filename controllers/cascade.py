"""One vehicle's whole controller: position laws, attitude loop, allocation.

Pure code: `VehicleController.step(state, command)` returns the 8 throttles. No sockets,
no files; the controller node (controllers/node.py) and the analytical reference model
(analysis/reference.py) both call it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from aircraft.model import VehicleModel
from bridge.frames import Mat3, Vec3
from controllers.allocation import Mixer
from controllers.attitude import AttitudeController
from controllers.gains import attitude_gains, position_gains
from controllers.position import Limits, PositionController


class VehicleState(NamedTuple):
    """What the controller measures. ENU / FLU, SI."""

    t: float  # s
    r: Vec3  # position, m
    v: Vec3  # velocity, m/s
    R: Mat3  # attitude, FLU into ENU
    w: Vec3  # body rates, rad/s, FLU


class Command(NamedTuple):
    r_d: Vec3  # m, ENU
    rdot_d: Vec3  # m/s, ENU
    yaw_d: float = 0.0  # rad from east, CCW: 0 faces the direction of flight


class Output(NamedTuple):
    throttles: tuple[float, ...]
    f: float  # commanded total thrust, N
    v_des: Vec3  # commanded thrust direction, ENU
    tau: Vec3  # commanded torque, N m, FLU


class VehicleController:
    def __init__(self, model: VehicleModel, law: str = "tracking", control_rate_hz: float = 90.0):
        if not control_rate_hz > 0:
            raise ValueError(f"control rate must be positive, got {control_rate_hz} Hz")
        self.model = model
        self.dt = 1.0 / control_rate_hz
        self.gains = position_gains(model.spec)
        self.limits = Limits.from_spec(model.spec)
        self.position = PositionController(self.gains, self.limits, model.mass_kg, model.world.g0_m_s2, law)
        self.attitude = AttitudeController(attitude_gains(model.spec, model.inertia_kgm2), model.inertia_kgm2)
        self.mixer = Mixer(model)

    @property
    def law(self) -> str:
        return self.position.law

    def step(self, s: VehicleState, c: Command) -> Output:
        v3 = s.R[2][2]  # vertical component of the body Z axis: the paper's v3
        f, v_des = self.position.update(s.r, s.v, v3, c.r_d, c.rdot_d, self.dt)
        tau = self.attitude.torque(s.R, s.w, v_des, c.yaw_d)
        return Output(self.mixer.throttles(f, tau), f, v_des, tau)


def tilt_deg(R: Mat3) -> float:
    """Inclination of the body Z axis from the vertical (the paper's phi, Eq. 20), deg."""
    return math.degrees(math.acos(max(-1.0, min(1.0, R[2][2]))))
