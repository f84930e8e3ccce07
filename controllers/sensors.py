"""Sensor models: what a vehicle's IMU, GNSS receiver, barometer, magnetometer and a
motion-capture system report, computed from the simulator's true state (pure code).

One `SensorSuite` per vehicle. Each control period its owner (the sim node, which has the
FDM; the analytical reference model, which has its rigid bodies) gives it the true state
(`Truth`) and gets back that period's `Readings`: the IMU every period, the others when
they fall due at their own rates. Every noise is drawn from one generator seeded with the
scenario's seed and the vehicle's number, in a fixed order, so a lockstep flight gives
the same readings, byte for byte, for the same seed.

Frames and units: body axes are forward-left-up (FLU), the world is the scenario's ENU
frame, all SI (m, m/s, m/s^2, rad, rad/s, s, the magnetic field in tesla). A `Spec`'s
field names carry their units. The numbers of the profiles (`PROFILES`) come from the
datasheets docs/sensors.md cites.

The models:
- IMU: specific force f = R^T (a - g) and body rates, each plus a bias and white noise.
  The reading is the mean over the control period that just ended (one per period, as an
  IMU that integrates over the period delivers it: PX4's delta velocity and delta angle),
  so its white noise has sigma = density * sqrt(control rate). The
  biases start at a turn-on value (sigma `*_bias_sigma_*`) and walk (random walk, density
  `*_bias_walk_*`).
- GNSS: position plus a first-order Gauss-Markov error (sigma, correlation time) plus
  white noise; velocity plus white noise; at `rate_hz`, `latency_s` late (the fix's time
  of validity travels with it), lost with probability `dropout` or during an outage
  event (then fix_type 1, no position).
- Barometer: height above the origin plus white noise plus a random-walk drift.
- Magnetometer: the world's field (strength, declination, inclination) in body axes plus
  white noise.
- Motion capture: position and attitude plus white noise, at `rate_hz`, `latency_s` late,
  a frame lost with probability `dropout`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, NamedTuple

import numpy as np

from bridge.frames import Mat3, Vec3

# --- what goes in and what comes out --------------------------------------------------------


class Truth(NamedTuple):
    """A vehicle's true state at one control period, as the plant knows it; `f` and `w_mean`
    are the means over the period that ended at t (what an integrating IMU reports)."""

    t: float  # s
    r: Vec3  # m, ENU
    v: Vec3  # m/s, ENU
    R: Mat3  # attitude: body FLU into ENU
    w_mean: Vec3  # body rates, rad/s, FLU: the period's mean
    f: Vec3  # specific force (non-gravitational acceleration), m/s^2, body FLU: the period's mean


class Imu(NamedTuple):
    f: Vec3  # specific force, m/s^2, body FLU (about (0, 0, +g) at hover)
    w: Vec3  # body rates, rad/s, FLU


class Gnss(NamedTuple):
    t_valid: float  # s: the time the fix describes (the reading's time minus the latency)
    r: Vec3  # m, ENU (NaN without a fix)
    v: Vec3  # m/s, ENU (NaN without a fix)
    fix_type: int  # GPS_FIX_TYPE: 1 no fix, 3 3-D fix, 6 RTK fixed
    eph_m: float  # horizontal 1-sigma accuracy the receiver claims, m
    epv_m: float  # vertical, m
    satellites: int
    hdop: float = 0.8  # horizontal dilution of precision
    vdop: float = 1.2
    vel_sigma_m_s: float = 0.05  # the velocity's claimed 1-sigma, m/s


class Baro(NamedTuple):
    height_m: float  # m above the scenario's origin


class Mag(NamedTuple):
    field_t: Vec3  # body FLU, T


class Mocap(NamedTuple):
    t_valid: float  # s
    r: Vec3  # m, ENU
    q: tuple[float, float, float, float]  # attitude quaternion (w, x, y, z), body FLU into ENU


class Readings(NamedTuple):
    """One control period's sensor data; a sensor not due (or not fitted) is None."""

    t: float  # s: when the readings were taken
    imu: Imu | None = None
    gnss: Gnss | None = None
    baro: Baro | None = None
    mag: Mag | None = None
    mocap: Mocap | None = None


# --- the sensors' parameters ----------------------------------------------------------------


@dataclass(frozen=True)
class ImuSpec:
    accel_noise_m_s2_rthz: float = 6.9e-4  # white noise density, m/s^2/sqrt(Hz)
    gyro_noise_rad_s_rthz: float = 4.9e-5  # rad/s/sqrt(Hz)
    accel_bias_sigma_m_s2: float = 0.05  # turn-on bias left after calibration, 1-sigma per axis
    gyro_bias_sigma_rad_s: float = 0.0017  # rad/s
    accel_bias_walk_m_s3_rthz: float = 1.0e-4  # bias random walk, m/s^2/sqrt(s)
    gyro_bias_walk_rad_s2_rthz: float = 1.0e-5  # rad/s/sqrt(s)


@dataclass(frozen=True)
class GnssSpec:
    rate_hz: float = 5.0
    latency_s: float = 0.11
    horizontal_sigma_m: float = 2.12  # Gauss-Markov error, 1-sigma per horizontal axis
    vertical_sigma_m: float = 3.5
    correlation_time_s: float = 60.0  # of the Gauss-Markov error
    noise_m: float = 0.05  # white noise on top, 1-sigma per axis
    velocity_sigma_m_s: float = 0.05  # white, per axis
    dropout: float = 0.0  # probability a fix is lost
    satellites: int = 12
    fix_type: int = 3  # what a good fix reports: 3 (3-D) or 6 (RTK fixed)
    hdop: float = 0.8  # what a good fix reports of its geometry
    vdop: float = 1.2


@dataclass(frozen=True)
class BaroSpec:
    rate_hz: float = 50.0
    noise_m: float = 0.1  # white, 1-sigma
    drift_m_rts: float = 0.01  # random walk of the offset, m/sqrt(s)
    offset_sigma_m: float = 0.1  # the offset left by zeroing on the ground before the flight, 1-sigma


@dataclass(frozen=True)
class MagSpec:
    rate_hz: float = 15.0
    noise_t: float = 2e-7  # white, 1-sigma per axis (2 milligauss)
    field_t: float = 2.3e-5  # the world's field strength (0.23 gauss)
    declination_deg: float = -21.5  # east of true north positive
    inclination_deg: float = -37.0  # below the horizontal positive (negative: the field points up)


@dataclass(frozen=True)
class MocapSpec:
    rate_hz: float = 120.0
    latency_s: float = 0.003
    position_sigma_m: float = 0.0002  # white, 1-sigma per axis
    attitude_sigma_rad: float = 0.002  # white, 1-sigma per axis (a small rotation)
    dropout: float = 0.01  # probability a frame is lost


KINDS: dict[str, type] = {"imu": ImuSpec, "gnss": GnssSpec, "baro": BaroSpec, "mag": MagSpec, "mocap": MocapSpec}
UNITS = {  # every parameter's unit, for the reference (docs/scenarios.md)
    "rate_hz": "Hz",
    "latency_s": "s",
    "satellites": "",
    "fix_type": "",
    "dropout": "",
    "hdop": "",
    "vdop": "",
}


MEANINGS = {  # what each parameter is, for the reference (docs/scenarios.md)
    "accel_noise_m_s2_rthz": "the accelerometer's white-noise density",
    "gyro_noise_rad_s_rthz": "the gyro's white-noise density",
    "accel_bias_sigma_m_s2": "the accelerometer's turn-on bias left after calibration, 1-sigma per axis",
    "gyro_bias_sigma_rad_s": "the gyro's turn-on bias, 1-sigma per axis",
    "accel_bias_walk_m_s3_rthz": "the accelerometer bias's random walk",
    "gyro_bias_walk_rad_s2_rthz": "the gyro bias's random walk",
    "rate_hz": "readings a second (due at the nearest control period)",
    "latency_s": "how late a reading arrives (to the nearest control period)",
    "horizontal_sigma_m": "the Gauss-Markov position error, 1-sigma per horizontal axis",
    "vertical_sigma_m": "the Gauss-Markov position error, 1-sigma vertical",
    "correlation_time_s": "the Gauss-Markov error's correlation time",
    "noise_m": "white noise on top, 1-sigma per axis",
    "velocity_sigma_m_s": "the velocity's white noise, 1-sigma per axis",
    "dropout": "the probability a reading is lost",
    "satellites": "satellites reported (GPS_RAW_INT)",
    "fix_type": "the fix type a good fix reports: 3 (3-D) or 6 (RTK fixed)",
    "hdop": "horizontal dilution of precision reported",
    "vdop": "vertical dilution of precision reported",
    "drift_m_rts": "the barometer offset's random walk",
    "offset_sigma_m": "the offset zeroing on the ground leaves, 1-sigma",
    "noise_t": "white noise, 1-sigma per axis",
    "field_t": "the world's field strength",
    "declination_deg": "the field's declination, east of true north",
    "inclination_deg": "the field's inclination, below the horizontal",
    "position_sigma_m": "position noise, 1-sigma per axis",
    "attitude_sigma_rad": "attitude noise, 1-sigma per axis (a small rotation)",
}


def unit_of(name: str) -> str:
    """The unit a parameter's name carries (its suffix)."""
    if name in UNITS:
        return UNITS[name]
    for suffix, unit in (
        ("_m_s2_rthz", "m/s^2/sqrt(Hz)"),
        ("_rad_s_rthz", "rad/s/sqrt(Hz)"),
        ("_m_s3_rthz", "m/s^2/sqrt(s)"),
        ("_rad_s2_rthz", "rad/s/sqrt(s)"),
        ("_m_s2", "m/s^2"),
        ("_rad_s", "rad/s"),
        ("_m_s", "m/s"),
        ("_m_rts", "m/sqrt(s)"),
        ("_t", "T"),
        ("_deg", "deg"),
        ("_rad", "rad"),
        ("_s", "s"),
        ("_m", "m"),
    ):
        if name.endswith(suffix):
            return unit
    return ""


@dataclass(frozen=True)
class SensorSpec:
    """The sensors one vehicle carries; a sensor it lacks is None. `profile` names where
    the numbers came from."""

    profile: str = "truth"
    imu: ImuSpec | None = None
    gnss: GnssSpec | None = None
    baro: BaroSpec | None = None
    mag: MagSpec | None = None
    mocap: MocapSpec | None = None

    @property
    def active(self) -> bool:
        """False for `truth`: no sensors, the controller reads the true state."""
        return self.imu is not None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"profile": self.profile}
        for kind in KINDS:
            spec = getattr(self, kind)
            if spec is not None:
                d[kind] = asdict(spec)
        return d

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "SensorSpec":
        """The inverse of to_dict (the sim node's --sensors)."""
        kw: dict[str, Any] = {"profile": d.get("profile", "truth")}
        for kind, cls in KINDS.items():
            if kind in d:
                kw[kind] = cls(**d[kind])
        return SensorSpec(**kw)


RTK = GnssSpec(
    rate_hz=10.0,
    horizontal_sigma_m=0.0085,
    vertical_sigma_m=0.015,
    correlation_time_s=30.0,
    noise_m=0.002,
    velocity_sigma_m_s=0.05,
    satellites=24,
    fix_type=6,
    hdop=0.6,
    vdop=0.9,
)
PROFILES: dict[str, SensorSpec] = {
    "truth": SensorSpec(),
    "mocap": SensorSpec("mocap", imu=ImuSpec(), mocap=MocapSpec()),
    "rtk": SensorSpec("rtk", imu=ImuSpec(), gnss=RTK, baro=BaroSpec(), mag=MagSpec()),
    "gnss": SensorSpec("gnss", imu=ImuSpec(), gnss=GnssSpec(), baro=BaroSpec(), mag=MagSpec()),
}
DEFAULT_PROFILE = "truth"


class SensorSpecError(ValueError):
    """A [sensors] table that does not describe sensors; the message names the key."""


def spec_for(profile: str, overrides: dict[str, dict[str, Any]] | None = None, where: str = "[sensors]") -> SensorSpec:
    """The profile's sensors with some parameters replaced ({kind: {name: value}}); a kind
    the profile lacks is fitted with its defaults when overridden. SensorSpecError names a
    bad profile, kind, parameter or value."""
    if profile not in PROFILES:
        raise SensorSpecError(f"{where} profile must be one of {', '.join(PROFILES)}, got {profile!r}")
    spec = PROFILES[profile]
    for kind, changes in (overrides or {}).items():
        table = f"{where[:-1]}.{kind}]" if where.endswith("]") else f"{where}.{kind}"
        if kind not in KINDS:
            raise SensorSpecError(f"{where}: no sensor {kind!r} (the sensors are {', '.join(KINDS)})")
        if not spec.active:
            raise SensorSpecError(
                f"{table}: the profile {profile!r} carries no sensors to set; choose one of "
                + ", ".join(p for p in PROFILES if PROFILES[p].active)
            )
        if not isinstance(changes, dict):
            raise SensorSpecError(f"{table} must be a table, got {changes!r}")
        names = {f.name: f for f in fields(KINDS[kind])}
        base = getattr(spec, kind) or KINDS[kind]()
        clean: dict[str, Any] = {}
        for name, value in changes.items():
            if name not in names:
                raise SensorSpecError(f"{table}: unknown key {name!r} (accepted: {', '.join(sorted(names))})")
            clean[name] = _check(f"{table} {name}", name, value)
        spec = replace(spec, **{kind: replace(base, **clean)})
    return spec


def _check(where: str, name: str, value: object) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SensorSpecError(f"{where} must be a finite number, got {value!r}")
    if name in ("satellites", "fix_type"):  # integers
        if not isinstance(value, int) or value < 0:
            raise SensorSpecError(f"{where} must be an integer >= 0, got {value!r}")
        return value
    if name == "dropout" and not 0.0 <= value < 1.0:
        raise SensorSpecError(f"{where} must be a probability in [0, 1), got {value!r}")
    if name in ("rate_hz", "correlation_time_s", "field_t") and value <= 0:
        raise SensorSpecError(f"{where} must be > 0, got {value!r}")
    if not name.endswith("_deg") and value < 0:
        raise SensorSpecError(f"{where} must be >= 0, got {value!r}")
    return float(value)


# --- sensor faults --------------------------------------------------------------------------


class SensorFault(NamedTuple):
    """A sensor fault of one vehicle from [[events]]: at at_s (s), `kind` is
    "gnss_outage" (value: its length, s), "imu_bias_step" (value: (accel m/s^2 FLU,
    gyro rad/s FLU), added to the biases) or "gnss_jump" (value: m ENU, added to the GNSS
    error, which then decays with its correlation time)."""

    at_s: float
    kind: str
    value: Any


@dataclass
class _Due:
    """A sensor's schedule: due at the control periods where k * rate / control rate
    reaches a new integer (period 0 included)."""

    rate_hz: float
    control_rate_hz: float
    last: int = -1

    def due(self, k: int) -> bool:
        n = math.floor(k * self.rate_hz / self.control_rate_hz + 1e-9)
        if n > self.last:
            self.last = n
            return True
        return False


def _matT_vec(R: Mat3, v: Vec3) -> Vec3:
    return (
        R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
        R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
        R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2],
    )


def quaternion_from_matrix(R: Mat3) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix, w >= 0."""
    m00, m01, m02 = R[0]
    m10, m11, m12 = R[1]
    m20, m21, m22 = R[2]
    tr = m00 + m11 + m22
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    return q if q[0] >= 0 else (-q[0], -q[1], -q[2], -q[3])


def quat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_from_rotvec(x: float, y: float, z: float) -> tuple[float, float, float, float]:
    a = math.sqrt(x * x + y * y + z * z)
    if a < 1e-12:
        return (1.0, 0.5 * x, 0.5 * y, 0.5 * z)
    s = math.sin(0.5 * a) / a
    return (math.cos(0.5 * a), x * s, y * s, z * s)


def earth_field_enu(spec: MagSpec) -> Vec3:
    """The magnetic field in the world's ENU axes, T (declination east of north,
    inclination below the horizontal)."""
    dec, inc = math.radians(spec.declination_deg), math.radians(spec.inclination_deg)
    h = spec.field_t * math.cos(inc)
    return (h * math.sin(dec), h * math.cos(dec), -spec.field_t * math.sin(inc))


class SensorSuite:
    """One vehicle's sensors: `sample(k, truth)` once per control period k, in order."""

    def __init__(
        self,
        spec: SensorSpec,
        seed: int,
        vehicle: int,
        control_rate_hz: float,
        faults: tuple[SensorFault, ...] = (),
    ):
        if not spec.active:
            raise ValueError("the truth profile has no sensors to model")
        self.spec, self.vehicle, self.rate = spec, vehicle, control_rate_hz
        self.dt = 1.0 / control_rate_hz
        self.rng = np.random.Generator(np.random.PCG64([int(seed), int(vehicle), 0x5E5]))
        imu = spec.imu or ImuSpec()
        self._imu = imu
        self._sig_f = imu.accel_noise_m_s2_rthz * math.sqrt(control_rate_hz)
        self._sig_w = imu.gyro_noise_rad_s_rthz * math.sqrt(control_rate_hz)
        self._walk_f = imu.accel_bias_walk_m_s3_rthz * math.sqrt(self.dt)
        self._walk_w = imu.gyro_bias_walk_rad_s2_rthz * math.sqrt(self.dt)
        b0 = self.rng.standard_normal(6)
        self.accel_bias = list(b0[:3] * imu.accel_bias_sigma_m_s2)
        self.gyro_bias = list(b0[3:] * imu.gyro_bias_sigma_rad_s)
        self._history: list[Truth] = []  # the truths of the last periods, for latencies
        self._keep = 1
        self.gnss_error = [0.0, 0.0, 0.0]
        if spec.gnss is not None:
            g = spec.gnss
            self._gnss_due = _Due(g.rate_hz, control_rate_hz)
            self._gnss_lag = int(round(g.latency_s * control_rate_hz))
            self._keep = max(self._keep, self._gnss_lag + 1)
            self._gm_a = math.exp(-self.dt / g.correlation_time_s)
            self._gm_q = math.sqrt(1.0 - self._gm_a * self._gm_a)
            self._gnss_sig = (g.horizontal_sigma_m, g.horizontal_sigma_m, g.vertical_sigma_m)
            e0 = self.rng.standard_normal(3)  # the error starts from its stationary spread
            self.gnss_error = [float(e0[j] * self._gnss_sig[j]) for j in range(3)]
        if spec.mocap is not None:
            self._mocap_due = _Due(spec.mocap.rate_hz, control_rate_hz)
            self._mocap_lag = int(round(spec.mocap.latency_s * control_rate_hz))
            self._keep = max(self._keep, self._mocap_lag + 1)
        self.baro_offset = 0.0
        if spec.baro is not None:
            self.baro_offset = float(self.rng.standard_normal()) * spec.baro.offset_sigma_m
            self._baro_due = _Due(spec.baro.rate_hz, control_rate_hz)
            self._baro_walk = spec.baro.drift_m_rts * math.sqrt(self.dt)
        if spec.mag is not None:
            self._mag_due = _Due(spec.mag.rate_hz, control_rate_hz)
            self._field = earth_field_enu(spec.mag)
        self._faults = sorted(faults, key=lambda f: f.at_s)
        self._outage_until = -math.inf
        self._started = False  # the first GNSS fix and mocap frame are never dropped: the filter starts from them
        self.events: list[dict[str, Any]] = []  # the faults as they took effect, for metrics.json

    def _apply_faults(self, t: float) -> None:
        while self._faults and t >= self._faults[0].at_s - 1e-9:
            f = self._faults.pop(0)
            ev: dict[str, Any] = {"t_s": round(t, 6), "event": f.kind}
            if f.kind == "gnss_outage":
                self._outage_until = t + float(f.value)
                ev["duration_s"] = float(f.value)
            elif f.kind == "imu_bias_step":
                accel, gyro = f.value
                self.accel_bias = [b + d for b, d in zip(self.accel_bias, accel, strict=True)]
                self.gyro_bias = [b + d for b, d in zip(self.gyro_bias, gyro, strict=True)]
                ev.update(accel_m_s2=list(accel), gyro_rad_s=list(gyro))
            elif f.kind == "gnss_jump":
                self.gnss_error = [e + d for e, d in zip(self.gnss_error, f.value, strict=True)]
                ev["jump_m"] = list(f.value)
            self.events.append(ev)

    def sample(self, k: int, truth: Truth) -> Readings:
        """The readings of control period k (0, 1, 2, ... in turn) from the truth of that period."""
        t = truth.t
        if self._faults:
            self._apply_faults(t)
        hist = self._history
        if not hist:
            hist.extend([truth] * self._keep)  # the vehicle sat at its start before the flight
        hist.append(truth)
        del hist[: len(hist) - self._keep - 1]
        # every period's draws, in one call and one order: imu noise 6, bias walk 6,
        # gnss gauss-markov 3, baro drift 1 (the due sensors draw their own after)
        n = self.rng.standard_normal(16)
        ab, gb = self.accel_bias, self.gyro_bias
        for j in range(3):
            ab[j] += self._walk_f * n[6 + j]
            gb[j] += self._walk_w * n[9 + j]
        f, w = truth.f, truth.w_mean
        imu = Imu(
            (
                f[0] + ab[0] + self._sig_f * n[0],
                f[1] + ab[1] + self._sig_f * n[1],
                f[2] + ab[2] + self._sig_f * n[2],
            ),
            (
                w[0] + gb[0] + self._sig_w * n[3],
                w[1] + gb[1] + self._sig_w * n[4],
                w[2] + gb[2] + self._sig_w * n[5],
            ),
        )
        spec = self.spec
        gnss = baro = mag = mocap = None
        if spec.gnss is not None:
            e = self.gnss_error
            for j in range(3):
                e[j] = self._gm_a * e[j] + self._gm_q * self._gnss_sig[j] * n[12 + j]
            if self._gnss_due.due(k):
                gnss = self._gnss(t, hist[-1 - self._gnss_lag], spec.gnss)
        if spec.baro is not None:
            self.baro_offset += self._baro_walk * n[15]
            if self._baro_due.due(k):
                baro = Baro(truth.r[2] + self.baro_offset + spec.baro.noise_m * float(self.rng.standard_normal()))
        if spec.mag is not None and self._mag_due.due(k):
            b = _matT_vec(truth.R, self._field)
            m = self.rng.standard_normal(3) * spec.mag.noise_t
            mag = Mag((b[0] + m[0], b[1] + m[1], b[2] + m[2]))
        if spec.mocap is not None and self._mocap_due.due(k):
            mocap = self._mocap(hist[-1 - self._mocap_lag], spec.mocap)
        self._started = True
        return Readings(t, imu, gnss, baro, mag, mocap)

    def _gnss(self, t: float, then: Truth, g: GnssSpec) -> Gnss:
        d = self.rng.standard_normal(7)  # white position 3, velocity 3, dropout 1
        if t < self._outage_until or (g.dropout and self._started and d[6] < _normal_quantile(g.dropout)):
            nan = (math.nan, math.nan, math.nan)
            return Gnss(then.t, nan, nan, 1, 99.99, 99.99, 0, 99.99, 99.99, 99.99)
        e = self.gnss_error
        r = (
            then.r[0] + e[0] + g.noise_m * d[0],
            then.r[1] + e[1] + g.noise_m * d[1],
            then.r[2] + e[2] + g.noise_m * d[2],
        )
        sv = g.velocity_sigma_m_s
        v = (then.v[0] + sv * d[3], then.v[1] + sv * d[4], then.v[2] + sv * d[5])
        eph = math.hypot(g.horizontal_sigma_m, g.noise_m)
        epv = math.hypot(g.vertical_sigma_m, g.noise_m)
        return Gnss(then.t, r, v, g.fix_type, eph, epv, g.satellites, g.hdop, g.vdop, g.velocity_sigma_m_s)

    def _mocap(self, then: Truth, m: MocapSpec) -> Mocap | None:
        d = self.rng.standard_normal(7)
        if m.dropout and self._started and d[6] < _normal_quantile(m.dropout):
            return None
        r = (
            then.r[0] + m.position_sigma_m * d[0],
            then.r[1] + m.position_sigma_m * d[1],
            then.r[2] + m.position_sigma_m * d[2],
        )
        q = quat_mul(
            quaternion_from_matrix(then.R),
            quat_from_rotvec(*(m.attitude_sigma_rad * d[3 + j] for j in range(3))),
        )
        return Mocap(then.t, r, q)


def _normal_quantile(p: float) -> float:
    """x with P(N(0,1) < x) = p (Acklam's rational approximation, |error| < 1.2e-9): a
    normal draw below it is an event of probability p, so a dropout takes no draw of its own."""
    return _QUANTILES.get(p) or _QUANTILES.setdefault(p, _acklam(p))


_QUANTILES: dict[float, float] = {}


def _acklam(p: float) -> float:
    a = (-3.969683028665376e01, 2.209460984245205e02, -2.759285104469687e02, 1.383577518672690e02,
         -3.066479806614716e01, 2.506628277459239e00)  # fmt: skip
    b = (-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01,
         -1.328068155288572e01)  # fmt: skip
    c = (-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e00, -2.549732539343734e00,
         4.374664141464968e00, 2.938163982698783e00)  # fmt: skip
    d = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)
    lo = 0.02425
    if p < lo:
        q = math.sqrt(-2 * math.log(p))
        return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / (
            (((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1
        )
    if p > 1 - lo:
        return -_acklam(1 - p)
    q = p - 0.5
    r = q * q
    return (
        (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5])
        * q
        / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1)
    )


@dataclass(frozen=True)
class SensorsConfig:
    """The scenario's [sensors]: a profile (or one per vehicle) and overrides
    ((kind, ((name, value), ...)), ...), where a value is a number or one per vehicle."""

    profile: str | tuple[str, ...] = DEFAULT_PROFILE
    overrides: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()

    def spec(self, vehicle: int, where: str = "[sensors]") -> SensorSpec:
        """Vehicle i's sensors (1-based): the i-th entry of every list."""
        return spec_for(
            _pick(self.profile, vehicle, f"{where} profile"),
            {kind: {k: _pick(v, vehicle, f"{where}.{kind} {k}") for k, v in items} for kind, items in self.overrides},
            where,
        )

    def check(self, where: str = "[sensors]", vehicles: int | None = None) -> None:
        """SensorSpecError naming the first bad key, for every vehicle a list has."""
        lengths = [len(self.profile)] if isinstance(self.profile, tuple) else []
        lengths += [len(v) for _, items in self.overrides for _, v in items if isinstance(v, tuple)]
        for i in range(1, max(lengths, default=1) + 1):
            self.spec(i, where)

    def lists(self) -> list[tuple[str, int]]:
        """(key, length) of every per-vehicle list."""
        out = [("profile", len(self.profile))] if isinstance(self.profile, tuple) else []
        return out + [
            (f"{kind}.{k}", len(v)) for kind, items in self.overrides for k, v in items if isinstance(v, tuple)
        ]

    def table(self) -> dict[str, Any]:
        """As a TOML [sensors] table."""
        d: dict[str, Any] = {"profile": list(self.profile) if isinstance(self.profile, tuple) else self.profile}
        for kind, items in self.overrides:
            d[kind] = {k: list(v) if isinstance(v, tuple) else v for k, v in items}
        return d


def _pick(value: Any, vehicle: int, where: str) -> Any:
    if isinstance(value, tuple):
        if vehicle > len(value):
            raise SensorSpecError(f"{where} lists {len(value)} values: one per vehicle is needed (vehicle {vehicle})")
        return value[vehicle - 1]
    return value
