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

from bridge.frames import Vec3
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
        # the filter integrates the period's mean specific force as if it were constant
        # over the period, while the motors and the ground effect change it within: more
        # process noise than the sensor's own white noise (docs/sensors.md, tuning)
        "accel_noise_scale": 30.0,
        "gyro_noise_scale": 10.0,
        "accel_bias_walk_scale": 3.0,
        "gyro_bias_walk_scale": 3.0,
        "gnss_noise_scale": 1.0,
        "baro_noise_scale": 1.0,
        "mag_noise_scale": 3.0,
        "mocap_noise_scale": 1.0,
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
        self.dt = dt = 1.0 / setup.control_rate_hz
        self.rate = setup.control_rate_hz
        self.g = setup.g_m_s2
        # the error state's layout: p 0-2, v 3-5, theta 6-8, b_a 9-11, b_g 12-14, then b_n, b_b
        n = 15
        self.i_n = self.i_b = -1
        if s.gnss is not None:
            self.i_n, n = n, n + 3
        if s.baro is not None:
            self.i_b, n = n, n + 1
        self.n = n
        imu = s.imu
        q = np.zeros(n)
        q[3:6] = (imu.accel_noise_m_s2_rthz * p["accel_noise_scale"]) ** 2 * dt
        q[6:9] = (imu.gyro_noise_rad_s_rthz * p["gyro_noise_scale"]) ** 2 * dt
        q[9:12] = (imu.accel_bias_walk_m_s3_rthz * p["accel_bias_walk_scale"]) ** 2 * dt
        q[12:15] = (imu.gyro_bias_walk_rad_s2_rthz * p["gyro_bias_walk_scale"]) ** 2 * dt
        self.gm_a = 1.0
        if s.gnss is not None:
            g = s.gnss
            self.gm_a = math.exp(-dt / g.correlation_time_s)
            self.gnss_var = (g.horizontal_sigma_m**2, g.horizontal_sigma_m**2, g.vertical_sigma_m**2)
            q[self.i_n : self.i_n + 3] = np.array(self.gnss_var) * (1 - self.gm_a**2)
        if s.baro is not None:
            q[self.i_b] = s.baro.drift_m_rts**2 * dt
        self.Q = np.diag(q)
        self.F = np.eye(n)
        for j in range(3):
            self.F[j, 3 + j] = dt
            self.F[6 + j, 12 + j] = -dt
            if self.i_n >= 0:
                self.F[self.i_n + j, self.i_n + j] = self.gm_a
        # the flat indices of F's entries that change with the state: rows 3-5, columns 6-11
        # (dv/dtheta, dv/db_a), then rows 6-8, columns 6-8 (dtheta/dtheta)
        self._f_at = np.array(
            [r * n + c for r in range(3, 6) for c in range(6, 12)]
            + [r * n + c for r in range(6, 9) for c in range(6, 9)]
        )
        if s.mag is not None:
            B = earth_field_enu(s.mag)
            self.mag_ref_yaw = math.atan2(B[0], B[1])  # the field's bearing, clockwise from north
            self.mag_h = math.hypot(B[0], B[1])
        # the nominal state, as plain floats (cheaper than numpy for a few numbers): x holds
        # p, v, (unused), b_a, b_g, b_n, b_b at the error state's indices; q the attitude
        self.initialised = False
        self.x = [0.0] * n
        self.q = (1.0, 0.0, 0.0, 0.0)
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
        self._dx = np.zeros(n)  # this period's correction, injected once after every fusion

    # --- the interface ----------------------------------------------------------------------
    def update(self, m: Readings) -> Estimate:
        t = m.t
        imu = m.imu
        if imu is None:
            raise EstimatorError(f"V{self.vehicle}: the ekf got no IMU reading at t = {t:.3f} s")
        if not self.initialised:
            self._initialise(m, imu.f)
        else:
            self._predict(imu.f, imu.w)  # the reading is the mean over the period that just ended
        self._t = t
        self._k += 1
        x = self.x
        self._ring[self._k % self._keep] = x[0:6]
        self._glitch = False
        self._dx[:] = 0.0
        self._fused = False
        if m.gnss is not None and m.gnss.fix_type >= 3:
            self._fuse_gnss(t, m.gnss)
        if m.mocap is not None:
            self._fuse_mocap(m.mocap)
        if m.baro is not None and self.i_b >= 0:
            self._fuse_baro(m.baro.height_m)
        if m.mag is not None and self.spec.mag is not None:
            self._fuse_mag(m.mag.field_t)
        if self._fused:
            self._inject(self._dx)
        return self._estimate(t, imu.w)

    # --- start ------------------------------------------------------------------------------
    def _initialise(self, m: Readings, f_body: Vec3) -> None:
        """From the first readings: position from the first fix, attitude from gravity and
        the magnetometer (or motion capture), the biases at zero with their turn-on spread."""
        s, n, x = self.spec, self.n, self.x
        P = np.zeros((n, n))
        if m.mocap is not None:
            x[0:3] = m.mocap.r
            self.q = m.mocap.q
            P[0:3, 0:3] = np.eye(3) * (s.mocap.position_sigma_m if s.mocap else 0.01) ** 2
            P[6:9, 6:9] = np.eye(3) * 0.01**2
        elif m.gnss is not None and m.gnss.fix_type >= 3:
            g = s.gnss
            assert g is not None
            x[0:3] = m.gnss.r
            x[3:6] = m.gnss.v
            # the fix holds the receiver's error b_n: dp = b_n + white, db_n = -b_n
            var = np.array(self.gnss_var)
            P[0:3, 0:3] = np.diag(var + g.noise_m**2)
            i = self.i_n
            P[i : i + 3, i : i + 3] = np.diag(var)
            P[0:3, i : i + 3] = P[i : i + 3, 0:3] = -np.diag(var)
        else:
            raise EstimatorError(f"V{self.vehicle}: no position at the first period to start the filter from")
        if m.mocap is None:
            self.q = self._attitude_from(np.array(f_body), np.array(m.mag.field_t) if m.mag is not None else None)
            P[6:8, 6:8] = np.eye(2) * 0.02**2
            P[8, 8] = 0.1**2
        vs = s.gnss.velocity_sigma_m_s if s.gnss is not None and m.mocap is None else 0.1
        P[3:6, 3:6] = np.eye(3) * vs**2
        imu = s.imu
        assert imu is not None
        P[9:12, 9:12] = np.eye(3) * imu.accel_bias_sigma_m_s2**2
        P[12:15, 12:15] = np.eye(3) * imu.gyro_bias_sigma_rad_s**2
        if self.i_b >= 0 and s.baro is not None:
            # the barometer was zeroed on the ground at the origin before the flight: its
            # offset starts at 0, known to what zeroing leaves
            P[self.i_b, self.i_b] = s.baro.offset_sigma_m**2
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
    def _predict(self, f_m: Vec3, w_m: Vec3) -> None:
        dt, x = self.dt, self.x
        fx, fy, fz = f_m[0] - x[9], f_m[1] - x[10], f_m[2] - x[11]
        wx, wy, wz = w_m[0] - x[12], w_m[1] - x[13], w_m[2] - x[14]
        R = _rows(self.q)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
        ax = r00 * fx + r01 * fy + r02 * fz
        ay = r10 * fx + r11 * fy + r12 * fz
        az = r20 * fx + r21 * fy + r22 * fz - self.g
        h = 0.5 * dt * dt
        x[0] += x[3] * dt + ax * h
        x[1] += x[4] * dt + ay * h
        x[2] += x[5] * dt + az * h
        x[3] += ax * dt
        x[4] += ay * dt
        x[5] += az * dt
        self.q = _normalised(quat_mul(self.q, quat_from_rotvec(wx * dt, wy * dt, wz * dt)))
        if self.i_n >= 0:
            i, a = self.i_n, self.gm_a
            x[i] *= a
            x[i + 1] *= a
            x[i + 2] *= a
        # dv/dtheta = -R [f]x dt, dv/db_a = -R dt, dtheta/dtheta = I - [w]x dt: one assignment
        # through the flat index of those 27 entries (each numpy call costs more than the sums)
        self.F.flat[self._f_at] = (
            -dt * (r01 * fz - r02 * fy), -dt * (r02 * fx - r00 * fz), -dt * (r00 * fy - r01 * fx),
            -dt * r00, -dt * r01, -dt * r02,
            -dt * (r11 * fz - r12 * fy), -dt * (r12 * fx - r10 * fz), -dt * (r10 * fy - r11 * fx),
            -dt * r10, -dt * r11, -dt * r12,
            -dt * (r21 * fz - r22 * fy), -dt * (r22 * fx - r20 * fz), -dt * (r20 * fy - r21 * fx),
            -dt * r20, -dt * r21, -dt * r22,
            1.0, dt * wz, -dt * wy,
            -dt * wz, 1.0, dt * wx,
            dt * wy, -dt * wx, 1.0,
        )  # fmt: skip
        F = self.F
        P = F @ self.P @ F.T
        P += self.Q
        self.P = P

    # --- measurements -----------------------------------------------------------------------
    def _past(self, t_valid: float, at: int) -> float:
        """Component `at` (0-5: position, velocity) of the nominal estimate at t_valid
        (before this period's corrections, which _scalar takes into account)."""
        back = min(int(round((self._t - t_valid) * self.rate)), self._k, self._keep - 1)
        if back <= 0:
            return self.x[at]
        return float(self._ring[(self._k - back) % self._keep, at])

    def _scalar(self, y: float, i: int, j: int, var: float) -> float:
        """Fuse a measurement of x[i] (+ x[j] when j >= 0) with innovation y and noise
        variance var, if it passes the gate; its test ratio."""
        P = self.P
        PHt = P[:, i] + P[:, j] if j >= 0 else P[:, i].copy()
        S = float(PHt[i] + (PHt[j] if j >= 0 else 0.0)) + var
        y -= float(self._dx[i] + (self._dx[j] if j >= 0 else 0.0))  # the corrections this period already made
        return self._take(y, PHt, S)

    def _row(self, y: float, h: np.ndarray, lo: int, var: float) -> float:
        """Fuse a measurement whose Jacobian is h on the states lo..lo+len(h) (the same gate)."""
        P = self.P
        PHt = P[:, lo : lo + len(h)] @ h
        S = float(h @ PHt[lo : lo + len(h)]) + var
        y -= float(h @ self._dx[lo : lo + len(h)])
        return self._take(y, PHt, S)

    def _take(self, y: float, PHt: np.ndarray, S: float) -> float:
        """The gate, and the update when it passes (P H^T and S of one scalar measurement)."""
        ratio = y * y / (S * self.p["gate_sigma"] ** 2)
        if ratio <= 1.0:
            K = PHt / S
            self.P -= K[:, None] * PHt[None, :]
            self._dx += K * y
            self._fused = True
        return ratio

    def _fuse_gnss(self, t: float, fix: Gnss) -> None:
        g = self.spec.gnss
        assert g is not None
        i, x = self.i_n, self.x
        sig = max(g.noise_m, 1e-4) * self.p["gnss_noise_scale"]
        ys = [fix.r[j] - (self._past(fix.t_valid, j) + x[i + j]) for j in range(3)]
        ratios = [self._scalar(ys[j], j, i + j, sig * sig) for j in range(3)]
        if max(ratios) > 1.0:
            self._glitch = True
            if self._rejected_since is None:
                self._rejected_since = t
            elif t - self._rejected_since > self.p["glitch_reset_s"]:
                # rejected too long: the filter must have drifted, not the receiver
                for j in range(3):
                    self.P[j, j] += ys[j] * ys[j]
                    self._scalar(ys[j], j, i + j, sig * sig)
                self._rejected_since = None
        else:
            self._rejected_since = None
        self._ratios["pos_h"] = max(ratios[0], ratios[1])
        self._ratios["pos_v"] = ratios[2]
        sv = g.velocity_sigma_m_s * self.p["gnss_noise_scale"]
        vr = [self._scalar(fix.v[j] - self._past(fix.t_valid, 3 + j), 3 + j, -1, sv * sv)
              for j in range(3)]  # fmt: skip
        self._ratios["vel"] = max(vr)

    def _fuse_mocap(self, mc: Mocap) -> None:
        s = self.spec.mocap
        assert s is not None
        sig = s.position_sigma_m * self.p["mocap_noise_scale"]
        r = [self._scalar(mc.r[j] - self._past(mc.t_valid, j), j, -1, sig * sig)
             for j in range(3)]  # fmt: skip
        self._ratios["pos_h"], self._ratios["pos_v"] = max(r[0], r[1]), r[2]
        # attitude: the small rotation from the estimate to the measurement, in body axes
        qi = (self.q[0], -self.q[1], -self.q[2], -self.q[3])
        d = quat_mul(qi, mc.q)
        sign = 2.0 if d[0] >= 0 else -2.0
        sa = s.attitude_sigma_rad * self.p["mocap_noise_scale"]
        for j in range(3):
            self._scalar(sign * d[1 + j], 6 + j, -1, sa * sa)

    def _fuse_baro(self, height_m: float) -> None:
        s = self.spec.baro
        assert s is not None
        sig = s.noise_m * self.p["baro_noise_scale"]
        self._scalar(height_m - (self.x[2] + self.x[self.i_b]), 2, self.i_b, sig * sig)

    def _fuse_mag(self, m_b: Vec3) -> None:
        s = self.spec.mag
        assert s is not None
        R = _rows(self.q)
        e = sum(R[0][k] * m_b[k] for k in range(3))
        n = sum(R[1][k] * m_b[k] for k in range(3))
        yaw_m = math.atan2(e, n)  # the measured field's bearing, clockwise from north
        y = (yaw_m - self.mag_ref_yaw + math.pi) % (2 * math.pi) - math.pi
        sig = s.noise_t / self.mag_h * self.p["mag_noise_scale"]
        # the world-up component of the body-axes attitude error: R's third row
        self._ratios["mag"] = self._row(y, np.array(R[2]), 6, sig * sig)

    def _inject(self, dx: np.ndarray) -> None:
        d = dx.tolist()
        x = self.x
        for j in range(self.n):
            x[j] += d[j]
        self.q = _normalised(quat_mul(self.q, quat_from_rotvec(d[6], d[7], d[8])))
        self._ring += dx[0:6]  # the past estimates take the same correction

    # --- out --------------------------------------------------------------------------------
    def _estimate(self, t: float, w_m: Vec3) -> Estimate:
        x, P = self.x, self.P
        R = _rows(self.q)
        flags = ATTITUDE | VELOCITY_HORIZ | VELOCITY_VERT | POS_HORIZ_REL | POS_HORIZ_ABS | POS_VERT_ABS
        if self._rejected_since is not None:
            flags |= CONST_POS_MODE
        if self._glitch:
            flags |= GPS_GLITCH
        r = self._ratios
        state = VehicleState(
            t,
            (x[0], x[1], x[2]),
            (x[3], x[4], x[5]),
            R,
            (w_m[0] - x[12], w_m[1] - x[13], w_m[2] - x[14]),
        )
        c = P[0:3, 0:3].tolist()
        cov = ((c[0][0], c[0][1], c[0][2]), (c[1][0], c[1][1], c[1][2]), (c[2][0], c[2][1], c[2][2]))
        health = Health(
            flags,
            r["vel"],
            r["pos_h"],
            r["pos_v"],
            r["mag"],
            math.sqrt(c[0][0] + c[1][1]),
            math.sqrt(c[2][2]),
        )
        return Estimate(state, cov, health)


def _rows(
    q: tuple[float, ...],
) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
    """The rotation matrix of a unit quaternion (w, x, y, z), as rows."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def _normalised(q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
