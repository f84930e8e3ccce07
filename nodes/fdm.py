"""One JSBSim multirotor of any airframe in aircraft/: load, initialise, take throttles, step,
report state in SI.

The JSBSim edge: JSBSim's feet, NED and FRD stay inside this class; what comes out is the
paper's frames (ENU position and velocity, FLU body rates, R from FLU into ENU) via
bridge/frames.py and bridge/units.py. Property nodes are cached (5x faster than names).
"""

from __future__ import annotations

import math
import os
from typing import Any, NamedTuple

os.environ.setdefault("JSBSIM_DEBUG", "0")  # no start-up banner in every node

import jsbsim  # noqa: E402

from aircraft import model as aircraft_model  # noqa: E402
from bridge import frames, units  # noqa: E402
from bridge.frames import Mat3, Vec3  # noqa: E402

_LAG_SETTLE_MAX = 2000
TURBULENCE_W20_KT = {"none": 0.0, "light": 15.0, "moderate": 30.0, "severe": 45.0}
TURBULENCE_SEVERITY = {"none": 0, "light": 3, "moderate": 4, "severe": 6}  # probability-of-exceedance index


_M_PER_FT = units.M_PER_FT


class FdmError(RuntimeError):
    """JSBSim failed to load the model or diverged."""


class FdmDiverged(FdmError):
    """The model's state left any physical range (after a crash, JSBSim's ground reactions can do that)."""


class FdmState(NamedTuple):
    """A vehicle's state as the simulator knows it (paper frames, SI)."""

    t: float  # simulated time, s
    r: Vec3  # position, m, ENU from the origin O
    v: Vec3  # velocity, m/s, ENU
    R: Mat3  # attitude, FLU into ENU
    w: Vec3  # body rates, rad/s, FLU
    euler_ned: Vec3  # (roll, pitch, heading), rad, as JSBSim/X-Plane report them
    geodetic: Vec3  # (lat rad, lon rad, height above the ground m)
    throttles: tuple[float, ...]  # the motors' actual (lagged) throttles


class Multirotor:
    """A JSBSim FDM of `aircraft/<vehicle>` stepped at fdm_rate_hz, one throttle per rotor."""

    def __init__(
        self,
        initial_enu: Vec3,
        *,
        origin_lat_deg: float,
        origin_lon_deg: float,
        fdm_rate_hz: float = 360.0,
        yaw_enu: float = 0.0,
        vehicle: str = aircraft_model.DEFAULT_VEHICLE,
        throttles: tuple[float, ...] | None = None,
        model: aircraft_model.VehicleModel | None = None,
    ):
        if fdm_rate_hz < 360.0:
            raise ValueError(f"fdm_rate_hz must be >= 360 (JSBSim's ground contacts diverge below), got {fdm_rate_hz}")
        self.model = model or aircraft_model.load(vehicle)
        self.dt = 1.0 / fdm_rate_hz
        self.tangent = frames.LocalTangentFrame(
            math.radians(origin_lat_deg), math.radians(origin_lon_deg), self.model.world.radius_m
        )
        root = str(self.model.xml_path.parent.parent)  # the folder on the aircraft path that holds it
        f = jsbsim.FGFDMExec(root_dir=root)
        f.set_debug_level(0)
        if not f.load_planet(str(aircraft_model.WORLD_FILE), False):
            raise FdmError(f"JSBSim could not load the planet {aircraft_model.WORLD_FILE}")
        f.set_aircraft_path(".")
        f.set_engine_path(".")
        f.set_systems_path(".")
        # dt before the model: JSBSim computes its filters' coefficients (the motor lag)
        # when it loads them, from the dt of that moment.
        f.set_dt(self.dt)
        if not f.load_model(self.model.name):
            raise FdmError(f"JSBSim could not load the aircraft {self.model.xml_path}")
        self.fdm = f
        pm = f.get_property_manager()
        node = pm.get_node
        n = len(self.model.rotors)
        # JSBSim's property nodes (checked below: a missing one is an FdmError)
        self._cmd: list[Any] = [node(f"fcs/rotor{j}/cmd-norm", False) for j in range(1, n + 1)]
        self._pos: list[Any] = [node(f"fcs/rotor{j}/pos-norm", False) for j in range(1, n + 1)]
        names = (
            "position/lat-geod-rad",
            "position/long-gc-rad",
            "position/h-agl-ft",
            "velocities/v-north-fps",
            "velocities/v-east-fps",
            "velocities/v-down-fps",
            "attitude/phi-rad",
            "attitude/theta-rad",
            "attitude/psi-rad",
            "velocities/p-rad_sec",
            "velocities/q-rad_sec",
            "velocities/r-rad_sec",
        )
        self._state_nodes: list[Any] = [node(nm, False) for nm in names]
        self._wind: list[Any] = [node(f"atmosphere/wind-{a}-fps", False) for a in ("north", "east", "down")]
        self._force: list[Any] = [node(f"forces/fb{a}-total-lbs", False) for a in "xyz"]
        self._mass: Any = node("inertia/mass-slugs", False)
        if any(x is None for x in self._cmd + self._pos + self._state_nodes + self._wind + self._force + [self._mass]):
            raise FdmError(f"{self.model.xml_path}: a property the bridge needs is missing")
        # flat_state's reads, bound once: a method lookup saved on each of 20 reads a period
        self._state_reads = [nd.get_double_value for nd in self._state_nodes]
        self._pos_reads = [nd.get_double_value for nd in self._pos]
        self._cmd_writes = [nd.set_double_value for nd in self._cmd]
        f["atmosphere/turb-type"] = 0  # still air unless a scenario asks for turbulence
        self.failed: frozenset[int] = frozenset()  # rotors (1-based) that give no thrust
        self.steps = 0
        self._reset(initial_enu, yaw_enu, throttles or (self.model.hover_throttle,) * n)

    def _reset(self, r0: Vec3, yaw_enu: float, throttles) -> None:
        f = self.fdm
        lat, lon, h = self.tangent.to_geodetic(r0)
        f["ic/lat-geod-rad"] = lat
        f["ic/long-gc-rad"] = lon
        f["ic/h-agl-ft"] = units.m_to_ft(h)
        f["ic/psi-true-rad"] = frames.heading_ned_from_yaw_enu(yaw_enu)
        for k in (
            "ic/u-fps",
            "ic/v-fps",
            "ic/w-fps",
            "ic/p-rad_sec",
            "ic/q-rad_sec",
            "ic/r-rad_sec",
            "ic/phi-rad",
            "ic/theta-rad",
        ):
            f[k] = 0.0
        self.set_throttles(throttles)
        # The motor lag is a JSBSim filter that starts at zero. Throttles are set before
        # run_ic(), and run_ic() is repeated until the filters sit at the commanded
        # throttle, so that the flight starts trimmed instead of sinking from the first step.
        for _ in range(_LAG_SETTLE_MAX):
            if not f.run_ic():
                raise FdmError("JSBSim run_ic() failed")
            if all(
                abs(p.get_double_value() - c.get_double_value()) < 1e-12
                for p, c in zip(self._pos, self._cmd, strict=True)
            ):
                break
        else:
            raise FdmError("the motor-lag filters did not settle at the initial throttle")
        self.steps = 0

    def set_throttles(self, throttles) -> None:
        """Rotor throttle commands T_j, each clipped to [0, 1]; a failed rotor's is 0."""
        # X-Plane's record has 8 slots; the rotors take theirs (zip stops at the shorter)
        for write, t in zip(self._cmd_writes, throttles):  # noqa: B905  # a keyword costs a period's call
            write(0.0 if t < 0.0 else 1.0 if t > 1.0 else float(t))
        if self.failed:
            for j in self.failed:
                self._cmd[j - 1].set_double_value(0.0)

    def fail_rotor(self, rotor: int) -> None:
        """Rotor `rotor` (1-based, as rotorN in the XML) gives no thrust from now on: its motor
        stops, spinning down through the motor lag, whatever it is commanded."""
        if not 1 <= rotor <= len(self._cmd):
            raise ValueError(f"{self.model.name} has rotors 1 to {len(self._cmd)}, not {rotor}")
        self.failed = self.failed | {rotor}
        self._cmd[rotor - 1].set_double_value(0.0)

    def set_wind(self, wind_enu: Vec3) -> None:
        """Constant wind: the air's velocity (where it goes), m/s, ENU."""
        n, e, d = frames.enu_to_ned(wind_enu)
        for node, value in zip(self._wind, (n, e, d), strict=True):
            node.set_double_value(units.m_to_ft(value))

    def set_turbulence(self, level: str, seed: int) -> None:
        """JSBSim's Tustin (MIL-F-8785C) turbulence at `level`, seeded for reproducible gusts.

        At low altitude the intensity is set by the wind speed at 20 ft: 15, 30 and 45 kt
        for light, moderate and severe turbulence (MIL-F-8785C). The gust filters scale
        with airspeed, so turbulence needs a mean wind or motion to show.
        """
        if level not in TURBULENCE_W20_KT:
            raise ValueError(f"turbulence must be one of {', '.join(TURBULENCE_W20_KT)}, got {level!r}")
        f = self.fdm
        f["simulation/randomseed"] = int(seed)
        if level == "none":
            f["atmosphere/turb-type"] = 0
            return
        f["atmosphere/turb-type"] = 4  # Tustin
        f["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = units.m_to_ft(
            TURBULENCE_W20_KT[level] * units.MPS_PER_KT
        )
        f["atmosphere/turbulence/milspec/severity"] = TURBULENCE_SEVERITY[level]

    def step(self, n: int = 1) -> None:
        """Advance n FDM steps of dt."""
        run = self.fdm.run
        for _ in range(n):
            if not run():
                raise FdmError("JSBSim run() returned false")
        self.steps += n

    def specific_force(self) -> Vec3:
        """JSBSim's non-gravitational force over the mass now, m/s^2, body FLU."""
        k = units.ft_to_m(1.0) / self._mass.get_double_value()
        fx, fy, fz = (nd.get_double_value() * k for nd in self._force)
        return frames.frd_to_flu((fx, fy, fz))

    def step_sensed(self, n: int) -> tuple[Vec3, Vec3]:
        """Advance n FDM steps of dt; (specific force m/s^2, body rates rad/s), both body
        FLU and the means over those steps: what an IMU integrating over them reads. The
        specific force is JSBSim's total non-gravitational force over the mass."""
        run = self.fdm.run
        fx = fy = fz = p = q = r = 0.0
        fb, nodes = self._force, self._state_nodes
        for _ in range(n):
            if not run():
                raise FdmError("JSBSim run() returned false")
            fx += fb[0].get_double_value()
            fy += fb[1].get_double_value()
            fz += fb[2].get_double_value()
            p += nodes[9].get_double_value()
            q += nodes[10].get_double_value()
            r += nodes[11].get_double_value()
        self.steps += n
        k = units.ft_to_m(1.0) / (self._mass.get_double_value() * n)  # lbf / slug = ft/s^2
        return (
            frames.frd_to_flu((fx * k, fy * k, fz * k)),
            frames.frd_to_flu((p / n, q / n, r / n)),
        )

    @property
    def t(self) -> float:
        return self.steps * self.dt

    def flat_state(self) -> tuple:
        """(t, r, v, euler_ned, w, geodetic, throttles) as in FdmState, without the rotation
        matrix: the sim node's hot path needs only these."""
        lat, lon, h_ft, vn, ve, vd, phi, theta, psi, p, q, r = [read() for read in self._state_reads]
        # NaN fails the comparison too; past 1e15 (ft, ft/s, rad/s) no state is a flight any more
        if not (h_ft * h_ft + vn * vn + ve * ve + vd * vd + p * p + q * q + r * r + phi + theta + psi) < 1e30:
            raise FdmDiverged(f"JSBSim diverged at t = {self.t:.4f} s")
        k = _M_PER_FT  # units.ft_to_m and frames' ned_to_enu and frd_to_flu, inlined: the sim's hot path
        h = h_ft * k
        return (
            self.steps * self.dt,
            self.tangent.to_enu(lat, lon, h),
            (ve * k, vn * k, -(vd * k)),
            (phi, theta, psi),
            (p, -q, -r),
            (lat, lon, h),
            tuple([read() for read in self._pos_reads]),
        )

    def state(self) -> FdmState:
        t, r, v, euler, w, geo, thr = self.flat_state()
        R = frames.attitude_enu_from_euler_ned(*euler)
        return FdmState(t=t, r=r, v=v, R=R, w=w, euler_ned=euler, geodetic=geo, throttles=thr)

    def property(self, name: str) -> float:
        """Any JSBSim property by name (slow path, for tests and tools)."""
        return self.fdm[name]
