"""The position-law interface: what a formation law is given each control period, and what it returns.

A position law turns a reference (where the vehicle should be, how fast, how it should
accelerate, which way it should face) and the vehicle's measured state into a thrust
command. Everything after that (the attitude loop, the allocation to the airframe's rotors)
is the project's. A law never sees a socket, a file or a process.

Write one as a class (subclassing `PositionLaw` is the easy way, but any class with the
same constructor and `update` will do):

    from controllers.law import Acceleration, PositionLaw

    class Springy(PositionLaw):
        defaults = {"kp": 4.0, "kd": 3.0}          # its parameters, with their defaults

        def update(self, inp):
            r, v = inp.state.r, inp.state.v
            kp, kd = self.params["kp"], self.params["kd"]
            return Acceleration(tuple(inp.ref.a[i] - kp * (r[i] - inp.ref.r[i]) - kd * (v[i] - inp.ref.v[i])
                                      for i in range(3)))

and fly it with `python -m bridge.launch --law mymodule:Springy`, or `[law] name =
"mymodule:Springy"` plus its own keys (`kp = 5.0`) in a scenario.

The constructor is called as `Law(params, airframe)`, once per vehicle, before any process
starts (to validate) and again in each vehicle's controller:
- `params`: a dict of the scenario's `[law]` keys except `name` (empty if none). Reject a
  bad one by raising `LawParamError(key, why)`; `PositionLaw.__init__` already rejects keys
  not in `defaults` and values whose type differs from the default's.
- `airframe`: an `Airframe` (mass, gravity, inertia, rotor count, limits, the airframe's
  control specification). A law may derive its gains from it.

`update(inp)` is called once per control period with a `LawInput`: the time, the period,
the vehicle's own state, its reference `ref`, the newest sample of every vehicle it hears
(`heard`, `Heard` records: the star's followers hear the leader, a mesh hears everyone),
its own number, and `slots`: a mapping from every vehicle number of the fleet to that
vehicle's `Reference` now, its slot on the formation's reference (the leader's path point
plus the slot's offset, turned with the path's heading in the leader's frame, with the
offset's rates). `slots[inp.vehicle]` is where the formation wants this vehicle, and
`slots[j].r - slots[inp.vehicle].r` the offset a consensus law keeps to vehicle j. `ref`
is what the project's failsafes and commands made of the reference (held while the leader
is lost, a goto, a mission); `slots` is the formation's alone. It returns either
- `ThrustCommand(f, v)`: collective thrust f (N) along the unit thrust direction v (ENU), or
- `Acceleration(a)`: the acceleration a (m/s^2, ENU, gravity not included) the vehicle
  should have. The project turns it into a thrust command with `thrust_for` (the paper's
  Eqs. 24-28), within the airframe's thrust and tilt limits.
The heading always follows the reference's yaw. A law may keep state between periods
(an integrator, a filter): each vehicle has its own instance. If `update` raises or returns
something that is not finite, the vehicle's controller names the law, the vehicle and the
time, and the flight stops cleanly with its logs complete up to that period.

A law that reads nothing of `LawInput` but the state, the reference and the period may
subclass `StateLaw` instead and define `thrust(state, ref, dt) -> (f, v)`: its `update` is
then that, and the controller calls `thrust` directly, without building the period's
`LawInput` (the project's own laws are written so).

Units SI; frames: ENU (x east, y north, z up) for positions, velocities and accelerations;
body rates in FLU (forward, left, up); R rotates FLU into ENU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping, NamedTuple

from aircraft.model import VehicleModel
from bridge.frames import Mat3, Vec3

ZERO: Vec3 = (0.0, 0.0, 0.0)
EMPTY_SLOTS: Mapping[int, "Reference"] = MappingProxyType({})


class VehicleState(NamedTuple):
    """What the controller measures of its own vehicle. ENU / FLU, SI."""

    t: float  # s
    r: Vec3  # position, m, ENU
    v: Vec3  # velocity, m/s, ENU
    R: Mat3  # attitude, FLU into ENU
    w: Vec3  # body rates, rad/s, FLU


class Reference(NamedTuple):
    """Where the vehicle should be now: position (m), velocity (m/s), acceleration (m/s^2),
    all ENU, and heading yaw (rad from east, counter-clockwise)."""

    r: Vec3
    v: Vec3 = ZERO
    a: Vec3 = ZERO
    yaw: float = 0.0


class Heard(NamedTuple):
    """The newest sample a vehicle has of another vehicle it hears (over MAVLink in the SIL).

    t_s is the time the sample was taken (s, the flight's clock); its age at time t is
    t - t_s. Position (m) and velocity (m/s) ENU."""

    vehicle: int
    t_s: float
    r: Vec3
    v: Vec3


class LawInput(NamedTuple):
    """Everything a law is given for one control period."""

    t: float  # s, the flight's clock
    dt: float  # s, the control period (the law is called once per period)
    state: VehicleState  # the vehicle's own measured state
    ref: Reference  # what it should do now
    heard: tuple[Heard, ...]  # the newest sample of every vehicle it hears (the star: the leader)
    vehicle: int  # its own number (1 leads)
    slots: Mapping[int, Reference] = EMPTY_SLOTS  # vehicle number -> where the formation wants it now


class ThrustCommand(NamedTuple):
    """Collective thrust f (N) along the unit thrust direction v (ENU)."""

    f: float
    v: Vec3


class Acceleration(NamedTuple):
    """The acceleration the vehicle should have, m/s^2, ENU, gravity not included."""

    a: Vec3


@dataclass(frozen=True)
class Limits:
    """An airframe's thrust and tilt limits: total thrust in [f_min_n, f_max_n] N, thrust
    axis at most phi_max_rad from the vertical."""

    f_min_n: float
    f_max_n: float
    phi_max_rad: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.f_min_n < self.f_max_n:
            raise ValueError(f"need 0 <= f_min < f_max, got f_min={self.f_min_n} N, f_max={self.f_max_n} N")
        if not 0.0 < self.phi_max_rad < math.pi / 2:
            raise ValueError(f"phi_max must be in (0, 90) deg, got {math.degrees(self.phi_max_rad)} deg")

    @classmethod
    def from_spec(cls, spec: dict[str, Any]) -> "Limits":
        """From the [position] table of an airframe's control.toml."""
        pos = spec["position"]
        return cls(pos["f_min_n"], pos["f_max_n"], math.radians(pos["phi_max_deg"]))


@dataclass(frozen=True)
class Airframe:
    """What a law may know of the vehicle it flies."""

    name: str  # the airframe's folder in aircraft/, e.g. "gyro200_x8"
    mass_kg: float
    g_m_s2: float  # gravity at the ground
    inertia_kgm2: Vec3  # about body X, Y, Z (FLU)
    rotors: int
    limits: Limits
    spec: Mapping[str, Any]  # the airframe's control.toml, as a dict (gains specification, limits)

    @classmethod
    def from_model(cls, model: VehicleModel) -> "Airframe":
        """From an aircraft.model.VehicleModel (the airframe's XML and control.toml)."""
        return cls(
            model.name,
            model.mass_kg,
            model.world.g0_m_s2,
            model.inertia_kgm2,
            len(model.rotors),
            Limits.from_spec(model.spec),
            model.spec,
        )


class LawParamError(ValueError):
    """A law's parameter is wrong; `key` names it."""

    def __init__(self, key: str, why: str):
        super().__init__(f"{key} {why}")
        self.key = key


class PositionLaw:
    """Base class of position laws (see the module docstring for the contract).

    Class attributes a law may set:
    - `defaults`: its parameters and their default values (numbers, booleans or strings);
    - `carry_forward`: True (the default) if the reference built from a vehicle it hears is
      carried forward to now by that vehicle's velocity (a sample is up to one link delay
      old); False to use the sample as it is (the paper's Eq. 30 to the letter).
    """

    defaults: Mapping[str, float | int | bool | str | None] = {}
    carry_forward: bool = True

    def __init__(self, params: Mapping[str, Any] | None = None, airframe: Airframe | None = None):
        self.params = check_params(self.defaults, params or {})
        self.airframe = airframe

    def update(self, inp: LawInput) -> ThrustCommand | Acceleration:
        raise NotImplementedError(f"{type(self).__name__} must define update(inp)")


class StateLaw(PositionLaw):
    """A position law that reads only the vehicle's own state, its reference and the control
    period: it defines `thrust(state, ref, dt)` (a VehicleState, a Reference, s) returning
    (f, v), the collective thrust (N) and the unit thrust direction (ENU), the same values
    `update` would return as a ThrustCommand. The controller calls `thrust` directly as long
    as a subclass does not override `update` (then `update` is called, as for any law)."""

    def thrust(self, state: VehicleState, ref: Reference, dt: float) -> tuple[float, Vec3]:
        raise NotImplementedError(f"{type(self).__name__} must define thrust(state, ref, dt)")

    def update(self, inp: LawInput) -> ThrustCommand:
        f, v = self.thrust(inp.state, inp.ref, inp.dt)
        return ThrustCommand(f, v)

    @staticmethod
    def direct(law: object) -> Any:
        """`law.thrust` if the controller may call it instead of `law.update`, else None."""
        if isinstance(law, StateLaw) and type(law).update is StateLaw.update:
            return law.thrust
        return None


def check_params(defaults: Mapping[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    """The defaults updated by params; a key not in defaults, or a value of another type than
    its default, is a LawParamError naming the key. Integers are accepted for floats; a
    default of None stands for a finite number that may be left unset."""
    out = dict(defaults)
    for key, value in params.items():
        if key not in defaults:
            accepted = ", ".join(sorted(defaults)) or "none"
            raise LawParamError(key, f"is not a parameter of this law (accepted: {accepted})")
        want = defaults[key]
        if want is None:  # a number that may be left unset
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        elif isinstance(want, bool) or not isinstance(want, (int, float)):
            ok = isinstance(value, type(want))
        else:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            value = float(value) if ok and isinstance(want, float) else value
        if not ok:
            kind = "a finite number" if want is None or isinstance(want, float) else type(want).__name__
            raise LawParamError(key, f"must be {kind} (default {want!r}), got {value!r}")
        out[key] = value
    return out


def altitude_thrust(mass: float, g: float, v3: float, accel_cmd: float, limits: Limits) -> tuple[float, bool]:
    """Eqs. 24-25: f = sat(m / v3 * (g + accel_cmd)) in N, with accel_cmd the vertical
    acceleration wanted (m/s^2) and v3 the vertical component of the body's thrust axis.
    Returns (f, saturated?)."""
    alpha3 = mass / max(v3, 1e-3) * (g + accel_cmd)
    if alpha3 < limits.f_min_n:
        return limits.f_min_n, True
    if alpha3 > limits.f_max_n:
        return limits.f_max_n, True
    return alpha3, False


def horizontal_direction(mass: float, f: float, accel_cmd: tuple[float, float], limits: Limits) -> tuple[Vec3, bool]:
    """Eqs. 26-28: v12 = sat(m / f * accel_cmd, sin(phi_max)); v = (v12, sqrt(1 - |v12|^2)).

    accel_cmd is the horizontal acceleration wanted (m/s^2, east, north). Returns (unit
    thrust direction v, ENU; saturated?)."""
    a1 = mass / f * accel_cmd[0]
    a2 = mass / f * accel_cmd[1]
    norm = math.hypot(a1, a2)
    smax = math.sin(limits.phi_max_rad)
    saturated = norm > smax
    if saturated:
        a1, a2 = a1 * smax / norm, a2 * smax / norm
    return (a1, a2, math.sqrt(max(0.0, 1.0 - a1 * a1 - a2 * a2))), saturated


def thrust_for(a: Vec3, v3: float, airframe: Airframe) -> ThrustCommand:
    """The thrust command that gives acceleration a (m/s^2, ENU, gravity not included) as
    nearly as the airframe's limits allow: the paper's Eqs. 24-28."""
    f, _ = altitude_thrust(airframe.mass_kg, airframe.g_m_s2, v3, a[2], airframe.limits)
    v, _ = horizontal_direction(airframe.mass_kg, f, (a[0], a[1]), airframe.limits)
    return ThrustCommand(f, v)
