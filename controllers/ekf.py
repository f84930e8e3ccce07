"""The project's EKF: an error-state Kalman filter that fuses the IMU with GNSS or motion
capture, the barometer and the magnetometer (pure code; docs/sensors.md has its equations).

Nominal state: position p and velocity v (m, m/s, ENU), attitude q (body FLU into ENU),
accelerometer and gyro biases b_a, b_g (body FLU), and, for the sensors fitted, the GNSS
position error b_n (m, ENU, a Gauss-Markov process as the receiver's) and the barometer's
offset b_b (m). The error state dx = [dp, dv, dtheta, db_a, db_g, (db_n), (db_b)] has the
attitude error dtheta in body axes: R_true = R Exp(dtheta).

Each period: predict over the period that just ended with the IMU's reading of it (the
period's mean specific force and rate); fuse what arrived (GNSS position and velocity, barometer, magnetometer heading,
motion-capture position and attitude), each against the estimate of its own time of
validity (a late measurement's innovation is taken against the buffered past estimate and
corrects the present state); inject dx into the nominal state.

Its noises come from the SensorSpec the vehicle carries (the datasheet figures), scaled by
the `[estimator]` keys below; docs/sensors.md says what was tuned and why.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from controllers.estimate import (
    ATTITUDE,
    CONST_POS_MODE,
    GPS_GLITCH,
    POS_HORIZ_ABS,
    POS_HORIZ_REL,
    POS_VERT_ABS,
    VELOCITY_HORIZ,
    VELOCITY_VERT,
    Estimate,
    EstimatorError,
    EstimatorSetup,
    Health,
)
from controllers.law import VehicleState
from controllers.sensors import Gnss, Mocap, Readings, earth_field_enu, quat_from_rotvec, quat_mul

HISTORY_S = 0.5  # s of past estimates kept for late measurements


def _skew(x: float, y: float, z: float) -> np.ndarray:
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _matrix(q: tuple[float, ...]) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat_of(R: np.ndarray) -> tuple[float, float, float, float]:
    from controllers.sensors import quaternion_from_matrix

    return quaternion_from_matrix(tuple(tuple(float(c) for c in row) for row in R))  # type: ignore[arg-type]  # 3x3


class Ekf:
    """The error-state EKF (docs/sensors.md). Keys of [estimator], each a factor on the
    figure the sensor spec gives (1: the datasheet's own):
    accel_noise_scale, gyro_noise_scale, accel_bias_walk_scale, gyro_bias_walk_scale,
    gnss_noise_scale, baro_noise_scale, mag_noise_scale, mocap_noise_scale; and
    gate_sigma (innovations beyond it are rejected) and glitch_reset_s (after rejecting
    the GNSS this long, the filter takes it anyway)."""

    defaults: dict[str, float] = {
        # the IMU reading is the period's last sample, held over the next period: the
        # specific force changes within it as the motors move, so the filter needs more
        # process noise than the sensor's own white noise (docs/sensors.md, tuning)
        "accel_noise_scale": 30.0,
        "gyro_noise_scale": 10.0,
        "accel_bias_walk_scale": 3.0,
        "gyro_bias_walk_scale": 3.0,
        "gnss_noise_scale": 1.0,
        "baro_noise_scale": 1.0,
        "mag_noise_scale": 3.0,
        "mocap_noise_scale": 2.0,
        "gate_sigma": 5.0,
        "glitch_reset_s": 2.0,
    }

    def __init__(self, setup: EstimatorSetup, params: dict[str, Any]):
        unknown = sorted(set(params) - set(self.defaults))
        if unknown:
            raise EstimatorError(
                f"[estimator] ekf has no key {unknown[0]!r} (its keys: {', '.join(sorted(self.defaults))})"
            )
        p = dict(self.defaults)
        for k, v in params.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise EstimatorError(f"[estimator] {k} must be a number > 0, got {v!r}")
            p[k] = float(v)
        self.p = p
        s = setup.sensors
        if s.imu is None or (s.gnss is None and s.mocap is None):
            raise EstimatorError("[estimator] ekf needs an IMU and a position source (gnss or mocap)")
        if s.mocap is None and s.mag is None:
            raise EstimatorError("[estimator] ekf needs a heading source: a magnetometer or motion capture")
        self.spec, self.vehicle = s, setup.vehicle
        self.dt = 1.0 / setup.control_rate_hz
        self.rate = setup.control_rate_hz
        self.g = setup.g_m_s2
        # error-state layout
        n = 15
        self.i_n = self.i_b = -1
        if s.gnss is not None:
            self.i_n, n = n, n + 3
        if s.baro is not None:
            self.i_b, n = n, n + 1
        self.n = n
        imu = s.imu
        dt = self.dt
        q = np.zeros(n)
        q[3:6] = (imu.accel_noise_m_s2_rthz * p["accel_noise_scale"]) ** 2 * dt
        q[6:9] = (imu.gyro_noise_rad_s_rthz * p["gyro_noise_scale"]) ** 2 * dt
        q[9:12] = (imu.accel_bias_walk_m_s3_rthz * p["accel_bias_walk_scale"]) ** 2 * dt
        q[12:15] = (imu.gyro_bias_walk_rad_s2_rthz * p["gyro_bias_walk_scale"]) ** 2 * dt
        if s.gnss is not None:
            g = s.gnss
            self.gm_a = math.exp(-dt / g.correlation_time_s)
            sig = np.array([g.horizontal_sigma_m, g.horizontal_sigma_m, g.vertical_sigma_m])
            q[self.i_n : self.i_n + 3] = sig**2 * (1 - self.gm_a**2)
            self.gnss_sig = sig
        if s.baro is not None:
            q[self.i_b] = s.baro.drift_m_rts**2 * dt
        self.Q = np.diag(q)
        self.F = np.eye(n)
        if s.gnss is not None:
            for j in range(3):
                self.F[self.i_n + j, self.i_n + j] = self.gm_a
        self.F[0:3, 3:6] = np.eye(3) * dt
        self.F[6:9, 12:15] = -np.eye(3) * dt
        if s.mag is not None:
            B = earth_field_enu(s.mag)
            self.mag_ref_yaw = math.atan2(B[0], B[1])  # the field's bearing, clockwise from north
            self.mag_h = math.hypot(B[0], B[1])
        self.initialised = False
        self.x_p = np.zeros(3)
        self.x_v = np.zeros(3)
        self.q = (1.0, 0.0, 0.0, 0.0)
        self.ba = np.zeros(3)
        self.bg = np.zeros(3)
        self.bn = np.zeros(3)
        self.bb = 0.0
        self.P = np.eye(n)
        # the estimates of position and velocity of the last periods (a ring, row k % keep),
        # each corrected by every later fusion: a late measurement is compared with what the
        # filter now believes the state was at its time of validity
        self._keep = int(HISTORY_S * self.rate) + 2
        self._ring = np.zeros((self._keep, 6))
        self._k = -1
        self._rejected_since: float | None = None
        self._ratios = {"vel": 0.0, "pos_h": 0.0, "pos_v": 0.0, "mag": 0.0}
        self._glitch = False
        self._t = 0.0

    # --- the interface ----------------------------------------------------------------------
    def update(self, m: Readings) -> Estimate:
        t = m.t
        imu = m.imu
        if imu is None:
            raise EstimatorError(f"V{self.vehicle}: the ekf got no IMU reading at t = {t:.3f} s")
        f = np.array(imu.f)
        w = np.array(imu.w)
        if not self.initialised:
            self._initialise(m, f)
        else:
            self._predict(f, w)  # the reading is the mean over the period that just ended
        self._t = t
        self._remember(t)
        self._glitch = False
        if m.gnss is not None and m.gnss.fix_type >= 3:
            self._fuse_gnss(t, m.gnss)
        if m.mocap is not None:
            self._fuse_mocap(t, m.mocap)
        if m.baro is not None and self.i_b >= 0:
            self._fuse_baro(m.baro.height_m)
        if m.mag is not None and self.spec.mag is not None:
            self._fuse_mag(np.array(m.mag.field_gauss))
        return self._estimate(t, w)

    # --- start ------------------------------------------------------------------------------
    def _initialise(self, m: Readings, f: np.ndarray) -> None:
        """From the first readings: position from the first fix, attitude from gravity and
        the magnetometer (or motion capture), the biases at zero with their turn-on spread."""
        s, n = self.spec, self.n
        P = np.zeros((n, n))
        if m.mocap is not None:
            self.x_p = np.array(m.mocap.r)
            self.q = m.mocap.q
            P[0:3, 0:3] = np.eye(3) * (s.mocap.position_sigma_m if s.mocap else 0.01) ** 2
            P[6:9, 6:9] = np.eye(3) * 0.01**2
        elif m.gnss is not None and m.gnss.fix_type >= 3:
            g = s.gnss
            assert g is not None
            self.x_p = np.array(m.gnss.r)
            self.x_v = np.array(m.gnss.v)
            # the fix holds the receiver's error b_n: dp = b_n + white, db_n = -b_n
            var = self.gnss_sig**2
            P[0:3, 0:3] = np.diag(var + g.noise_m**2)
            i = self.i_n
            P[i : i + 3, i : i + 3] = np.diag(var)
            P[0:3, i : i + 3] = P[i : i + 3, 0:3] = -np.diag(var)
        else:
            raise EstimatorError(f"V{self.vehicle}: no position at the first period to start the filter from")
        if m.mocap is None:
            self.q = self._attitude_from(f, np.array(m.mag.field_gauss) if m.mag is not None else None)
            P[6:8, 6:8] = np.eye(2) * 0.02**2
            P[8, 8] = 0.1**2
        vs = s.gnss.velocity_sigma_m_s if s.gnss is not None and m.mocap is None else 0.1
        P[3:6, 3:6] = np.eye(3) * vs**2
        imu = s.imu
        assert imu is not None
        P[9:12, 9:12] = np.eye(3) * imu.accel_bias_sigma_m_s2**2
        P[12:15, 12:15] = np.eye(3) * imu.gyro_bias_sigma_rad_s**2
        if self.i_b >= 0 and s.baro is not None:
            P[self.i_b, self.i_b] = s.baro.noise_m**2
            self.bb = 0.0 if m.baro is None else float(m.baro.height_m - self.x_p[2])
        self.P = P
        self.initialised = True

    def _attitude_from(self, f: np.ndarray, mag: np.ndarray | None) -> tuple[float, float, float, float]:
        up = f / np.linalg.norm(f)  # world up in body axes (a hovering vehicle feels +g up)
        if mag is None:
            north = np.array([0.0, 1.0, 0.0])
        else:
            h = mag - mag.dot(up) * up
            h /= np.linalg.norm(h)
            dec = math.radians(self.spec.mag.declination_deg) if self.spec.mag else 0.0
            # magnetic north is `dec` clockwise of true north: turn back anticlockwise about up
            c, sn = math.cos(dec), math.sin(dec)
            north = h * c + np.cross(up, h) * sn + up * up.dot(h) * (1 - c)
        north = north - north.dot(up) * up
        north /= np.linalg.norm(north)
        east = np.cross(north, up)
        return _quat_of(np.array([east, north, up]))  # rows: the world's axes in body axes

    # --- predict ----------------------------------------------------------------------------
    def _predict(self, f_m: np.ndarray, w_m: np.ndarray) -> None:
        dt = self.dt
        f = f_m - self.ba
        w = w_m - self.bg
        R = _matrix(self.q)
        a = R @ f
        a[2] -= self.g
        self.x_p = self.x_p + self.x_v * dt + 0.5 * a * dt * dt
        self.x_v = self.x_v + a * dt
        dq = quat_from_rotvec(*(w * dt))
        q = quat_mul(self.q, dq)
        norm = math.sqrt(sum(c * c for c in q))
        self.q = (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
        if self.i_n >= 0:
            self.bn = self.bn * self.gm_a
        F = self.F
        F[3:6, 6:9] = -R @ _skew(*f) * dt
        F[3:6, 9:12] = -R * dt
        F[6:9, 6:9] = np.eye(3) - _skew(*w) * dt
        self.P = F @ self.P @ F.T + self.Q

    # --- measurements -----------------------------------------------------------------------
    def _remember(self, t: float) -> None:
        self._k += 1
        row = self._ring[self._k % self._keep]
        row[0:3] = self.x_p
        row[3:6] = self.x_v

    def _past(self, t_valid: float) -> tuple[np.ndarray, np.ndarray]:
        """The estimate of position and velocity at t_valid (the nearest period kept)."""
        back = min(int(round((self._t - t_valid) * self.rate)), self._k, self._keep - 1)
        if back <= 0:
            return self.x_p, self.x_v
        row = self._ring[(self._k - back) % self._keep]
        return row[0:3], row[3:6]

    def _fuse(self, y: np.ndarray, H: np.ndarray, Rm: np.ndarray) -> tuple[float, bool]:
        """One measurement (innovation y, Jacobian H, noise Rm); (its test ratio, taken?)."""
        P = self.P
        PHt = P @ H.T
        S = H @ PHt + Rm
        Sinv = np.linalg.inv(S)
        ratio = float(y @ Sinv @ y) / (self.p["gate_sigma"] ** 2 * len(y))
        if ratio > 1.0:
            return ratio, False
        K = PHt @ Sinv
        dx = K @ y
        IKH = np.eye(self.n) - K @ H
        self.P = IKH @ P @ IKH.T + K @ Rm @ K.T  # Joseph form: stays symmetric and positive
        self._inject(dx)
        return ratio, True

    def _inject(self, dx: np.ndarray) -> None:
        self.x_p = self.x_p + dx[0:3]
        self.x_v = self.x_v + dx[3:6]
        self._ring += dx[0:6]  # the past estimates take the same correction
        q = quat_mul(self.q, quat_from_rotvec(*dx[6:9]))
        norm = math.sqrt(sum(c * c for c in q))
        self.q = (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
        self.ba = self.ba + dx[9:12]
        self.bg = self.bg + dx[12:15]
        if self.i_n >= 0:
            self.bn = self.bn + dx[self.i_n : self.i_n + 3]
        if self.i_b >= 0:
            self.bb += float(dx[self.i_b])

    def _fuse_gnss(self, t: float, fix: Gnss) -> None:
        g = self.spec.gnss
        assert g is not None
        p_then, v_then = self._past(fix.t_valid)
        n, i = self.n, self.i_n
        H = np.zeros((3, n))
        H[:, 0:3] = np.eye(3)
        H[:, i : i + 3] = np.eye(3)
        y = np.array(fix.r) - (p_then + self.bn)
        sig = max(g.noise_m, 1e-4) * self.p["gnss_noise_scale"]
        ratio, ok = self._fuse(y, H, np.eye(3) * sig * sig)
        forced = False
        if not ok:
            self._glitch = True
            if self._rejected_since is None:
                self._rejected_since = t
            elif t - self._rejected_since > self.p["glitch_reset_s"]:
                forced = True  # rejected too long: the filter must have drifted, not the receiver
        if ok:
            self._rejected_since = None
        if forced:
            self.P[0:3, 0:3] += np.diag(y * y)
            self._fuse(y, H, np.eye(3) * sig * sig)
            self._rejected_since = None
        self._ratios["pos_h"] = ratio
        self._ratios["pos_v"] = ratio
        Hv = np.zeros((3, n))
        Hv[:, 3:6] = np.eye(3)
        yv = np.array(fix.v) - v_then
        sv = g.velocity_sigma_m_s * self.p["gnss_noise_scale"]
        self._ratios["vel"], _ = self._fuse(yv, Hv, np.eye(3) * sv * sv)

    def _fuse_mocap(self, t: float, mc: Mocap) -> None:
        s = self.spec.mocap
        assert s is not None
        p_then, _ = self._past(mc.t_valid)
        H = np.zeros((3, self.n))
        H[:, 0:3] = np.eye(3)
        sig = s.position_sigma_m * self.p["mocap_noise_scale"]
        self._ratios["pos_h"], _ = self._fuse(np.array(mc.r) - p_then, H, np.eye(3) * sig * sig)
        self._ratios["pos_v"] = self._ratios["pos_h"]
        # attitude: the small rotation from the estimate to the measurement, in body axes
        qi = (self.q[0], -self.q[1], -self.q[2], -self.q[3])
        d = quat_mul(qi, mc.q)
        if d[0] < 0:
            d = (-d[0], -d[1], -d[2], -d[3])
        y = 2.0 * np.array(d[1:])
        Ha = np.zeros((3, self.n))
        Ha[:, 6:9] = np.eye(3)
        sa = s.attitude_sigma_rad * self.p["mocap_noise_scale"]
        self._fuse(y, Ha, np.eye(3) * sa * sa)

    def _fuse_baro(self, height_m: float) -> None:
        s = self.spec.baro
        assert s is not None
        H = np.zeros((1, self.n))
        H[0, 2] = 1.0
        H[0, self.i_b] = 1.0
        y = np.array([height_m - (self.x_p[2] + self.bb)])
        sig = s.noise_m * self.p["baro_noise_scale"]
        self._fuse(y, H, np.array([[sig * sig]]))

    def _fuse_mag(self, m_b: np.ndarray) -> None:
        s = self.spec.mag
        assert s is not None
        R = _matrix(self.q)
        m_w = R @ m_b
        yaw_m = math.atan2(m_w[0], m_w[1])  # the measured field's bearing, clockwise from north
        y = (yaw_m - self.mag_ref_yaw + math.pi) % (2 * math.pi) - math.pi
        H = np.zeros((1, self.n))
        H[0, 6:9] = R[2, :]  # the world-up component of the body-axes attitude error
        sig = s.noise_gauss / self.mag_h * self.p["mag_noise_scale"]
        self._ratios["mag"], _ = self._fuse(np.array([y]), H, np.array([[sig * sig]]))

    # --- out --------------------------------------------------------------------------------
    def _estimate(self, t: float, w_m: np.ndarray) -> Estimate:
        R = _matrix(self.q)
        w = w_m - self.bg
        P = self.P
        flags = ATTITUDE | VELOCITY_HORIZ | VELOCITY_VERT | POS_HORIZ_REL | POS_HORIZ_ABS | POS_VERT_ABS
        if self._rejected_since is not None:
            flags |= CONST_POS_MODE
        if self._glitch:
            flags |= GPS_GLITCH
        r = self._ratios
        state = VehicleState(
            t,
            (float(self.x_p[0]), float(self.x_p[1]), float(self.x_p[2])),
            (float(self.x_v[0]), float(self.x_v[1]), float(self.x_v[2])),
            tuple(tuple(float(c) for c in row) for row in R),  # type: ignore[arg-type]  # 3x3
            (float(w[0]), float(w[1]), float(w[2])),
        )
        cov = tuple(tuple(float(c) for c in row) for row in P[0:3, 0:3])
        health = Health(
            flags,
            r["vel"],
            r["pos_h"],
            r["pos_v"],
            r["mag"],
            math.sqrt(P[0, 0] + P[1, 1]),
            math.sqrt(P[2, 2]),
        )
        return Estimate(state, cov, health)  # type: ignore[arg-type]  # 3x3
