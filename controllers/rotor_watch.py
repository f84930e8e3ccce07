"""Rotor failure detection from the vehicle's own motion. Pure code.

The vehicle knows what it asked of its rotors (the wrench [f, tau] of the throttles it sent,
through the motor's first-order lag) and sees what it got: from two consecutive states, the
torque J dw/dt + w x J w (body FLU, N m) and the thrust m (dv/dt + g z) . b3 (N). A rotor
that gives nothing leaves a residual got - asked of about -c_j Gamma_j, where c_j is the
thrust it was asked for and Gamma_j its column of the allocation matrix (thrust, roll and
pitch arms, reaction torque). Rotor j is judged failed when, for CONFIRM_PERIODS periods in
a row, the residual is that rotor's signature: nearer to -c_j Gamma_j than MATCH of the
signature's size, and the best match among the rotors.

It reads no rotor telemetry (not the sim's actual-throttle record): only the states the
control law already uses. Aerodynamic drag and ground contact are not in its model: it
watches only above MIN_HEIGHT_M, and the match is loose enough for drag at formation speeds.
"""

from __future__ import annotations

import math
from typing import Any, cast

from aircraft.model import VehicleModel
from controllers import kernels
from controllers.allocation import Mixer, gamma_matrix
from controllers.law import VehicleState

CONFIRM_PERIODS = 3  # consecutive periods with the same rotor's signature (33 ms at 90 Hz)
MATCH = 0.5  # |residual - signature| below this share of |signature|
MIN_THRUST_N = 0.3  # a rotor asked for less than this cannot be told from noise
MIN_HEIGHT_M = 0.5  # m above the ground: below, contact forces are in the motion
WARM_UP_PERIODS = 8  # after a reset, periods of states before judging: the lag forgets its unknown start


class RotorWatch:
    """Watches one vehicle's rotors: `check(state, mixer)` each period before the cascade runs."""

    def __init__(
        self, model: VehicleModel, control_rate_hz: float, fdm_rate_hz: float = 360.0, motor_tau_s: float | None = None
    ):
        """`motor_tau_s`: the plant's motor lag (s), the model's by default; 0 for a plant without one."""
        self.model = model
        self.period = 1.0 / control_rate_hz
        self.m, self.g = model.mass_kg, model.world.g0_m_s2
        self.J = model.inertia_kgm2
        self.arm = model.arm_length_m
        # JSBSim's motor lag over one period, as weights of (output at the start, new input, old input)
        tau = model.motor_tau_s if motor_tau_s is None else motor_tau_s
        weights: tuple[tuple[float, float, float], tuple[float, float, float]] = (
            ((0.0, 1.0, 0.0),) * 2
            if tau == 0
            else _lag_weights(tau, fdm_rate_hz, int(round(fdm_rate_hz / control_rate_hz)))
        )
        self._lag_end, self._lag_mean = weights
        L = self.arm
        # each rotor's [f, tau / L] per unit throttle (N), and its size
        cols = [(col[0], col[1] / L, col[2] / L, col[3] / L) for col in gamma_matrix(model).T * model.kf_n]
        self._signature = tuple((*map(float, col), math.sqrt(sum(float(v) ** 2 for v in col))) for col in cols)
        # |residual| below this cannot be within MATCH of a signature of MIN_THRUST_N or more
        self._quiet2 = ((1.0 - MATCH) * MIN_THRUST_N) ** 2
        # The thrust residual alone rules most periods out. Rotor j matches only if
        # |e0 + u k0| <= |e + u k| < MATCH u size, so e0 < -u (k0 - MATCH size), and with
        # u k0 >= MIN_THRUST_N, e0 < -MIN_THRUST_N (1 - MATCH size / k0). Half that bound, so
        # round-off cannot rule out a match; no bound where a rotor's torque arms are so long
        # that its thrust alone says nothing (then every period is judged in full).
        c = min((1.0 - MATCH * sig[4] / sig[0]) if sig[0] > 0 else 0.0 for sig in self._signature)
        self._thrust_bound = -0.5 * MIN_THRUST_N * c if c > 0 else math.inf
        # what the compiled lag and residual read (controllers/_kernels.c), all of it fixed here
        self.flat = tuple(
            float(x)
            for x in (
                *self._lag_end,
                *self._lag_mean,
                self.m,
                self.g,
                *self.J,
                self.arm,
                self.period,
                self._thrust_bound,
                self._quiet2,
                MIN_HEIGHT_M,
            )
        )
        self.compiled = kernels.rotor_residual  # None: check() runs its Python alone
        self.failed: set[int] = set()
        self.reset()

    def reset(self) -> None:
        """Forget the last state (after a gap in the states, or while disarmed)."""
        self._prev: VehicleState | None = None
        # (the rotors' wrench at the last state as the lag has it, its input then)
        self._lag: tuple[Any, ...] | None = None
        self._streak = (0, 0)  # (rotor, periods in a row)
        self._warm = 0  # periods of states since the reset

    def check(self, s: VehicleState, mixer: Mixer) -> int | None:
        """A rotor (1-based) newly judged failed at this state, or None. `mixer` is the
        allocation that produced the throttles flown since the last state (controllers/allocation.py)."""
        prev, self._prev = self._prev, s
        sent, lag = mixer.sent, self._lag
        if prev is None or lag is None:
            # The lag's output at the start is not known: taken to be what was sent, and not
            # judged on until WARM_UP_PERIODS have made it forget that guess.
            self._lag = None if prev is None else (sent, sent)
            return None
        self._warm += 1
        if self.compiled is not None:  # the lag and the residual below, to the bit
            got = self.compiled(prev, s, lag, sent, self._warm >= WARM_UP_PERIODS, self.flat)
            if got is not None:
                self._lag, e = got
                if e is None:
                    self._streak = (0, 0)
                    return None
                return self._match(e, mixer)
        # One body on locals: this runs every period of every vehicle.
        (y00, y01, y02, y03), (b0, b1, b2, b3) = lag
        s0, s1, s2, s3 = sent
        (a, b, c), (am, bm, cm) = self._lag_end, self._lag_mean
        self._lag = (
            (
                a * y00 + b * s0 + c * b0,
                a * y01 + b * s1 + c * b1,
                a * y02 + b * s2 + c * b2,
                a * y03 + b * s3 + c * b3,
            ),
            sent,
        )
        dt = s.t - prev.t
        if s.r[2] < MIN_HEIGHT_M or self._warm < WARM_UP_PERIODS or not 0.5 * self.period < dt < 1.5 * self.period:
            self._streak = (0, 0)  # on the ground, warming up, or a state lost or repeated
            return None
        # The wrench that moved the vehicle from prev to s: tau = J dw/dt + w x (J w) (body
        # FLU, N m), and the thrust m (dv/dt + g z) along the mean body z axis (N).
        (u0, v0, w0), (u1, v1, w1) = prev.v, s.v
        Ra, Rb = prev.R, s.R
        e0 = 0.5 * self.m * (
            ((u1 - u0) / dt) * (Ra[0][2] + Rb[0][2])
            + ((v1 - v0) / dt) * (Ra[1][2] + Rb[1][2])
            + ((w1 - w0) / dt + self.g) * (Ra[2][2] + Rb[2][2])
        ) - (am * y00 + bm * s0 + cm * b0)
        if e0 > self._thrust_bound:  # no rotor's loss can look like this thrust (see __init__)
            self._streak = (0, 0)
            return None
        I1, I2, I3 = self.J
        (p0, q0, r0), (p1, q1, r1) = prev.w, s.w
        p, q, r = 0.5 * (p0 + p1), 0.5 * (q0 + q1), 0.5 * (r0 + r1)
        L = self.arm
        e1 = (I1 * (p1 - p0) / dt + (I3 - I2) * q * r - (am * y01 + bm * s1 + cm * b1)) / L
        e2 = (I2 * (q1 - q0) / dt + (I1 - I3) * r * p - (am * y02 + bm * s2 + cm * b2)) / L
        e3 = (I3 * (r1 - r0) / dt + (I2 - I1) * p * q - (am * y03 + bm * s3 + cm * b3)) / L
        if e0 * e0 + e1 * e1 + e2 * e2 + e3 * e3 < self._quiet2:  # smaller than any rotor's signature could match
            self._streak = (0, 0)
            return None
        return self._match((e0, e1, e2, e3), mixer)

    def _match(self, e: tuple[float, float, float, float], mixer: Mixer) -> int | None:
        """The rotor whose signature the residual e (thrust N, torques / arm N) is, once it
        has been for CONFIRM_PERIODS periods in a row; else None."""
        e0, e1, e2, e3 = e
        best, best_miss = 0, math.inf
        for j, u in enumerate(mixer.last, start=1):
            k0, k1, k2, k3, size = self._signature[j - 1]  # of a unit throttle, in N
            if j in self.failed or u * k0 < MIN_THRUST_N:
                continue
            # the residual if rotor j gave nothing: -u (k0, k1, k2, k3)
            d0, d1, d2, d3 = e0 + u * k0, e1 + u * k1, e2 + u * k2, e3 + u * k3
            miss = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3) / (u * size)
            if miss < best_miss:
                best, best_miss = j, miss
        if best_miss >= MATCH:
            self._streak = (0, 0)
            return None
        rotor, n = self._streak
        n = n + 1 if rotor == best else 1
        self._streak = (best, n)
        if n < CONFIRM_PERIODS:
            return None
        self.failed.add(best)
        self.reset()
        return best


def _lag_weights(
    tau_s: float, fdm_rate_hz: float, substeps: int
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """JSBSim's lag_filter (Tustin: y_n = ca (x_n + x_n-1) + cb y_n-1) over one control period
    of `substeps` FDM steps with a new input u from its first step on: the output at the
    period's end and its mean over the period's steps, each as weights of (y at the start,
    u, the input before u)."""
    dt = 1.0 / fdm_rate_hz
    ca = dt / tau_s / (2.0 + dt / tau_s)
    cb = (2.0 - dt / tau_s) / (2.0 + dt / tau_s)
    y: tuple[float, float, float] = (1.0, 0.0, 0.0)  # weights of (y0, u, u_before)
    total = [0.0, 0.0, 0.0]
    prev_in = (0.0, 0.0, 1.0)
    for _ in range(substeps):
        # JSBSim computes the forces of a step before its flight controls: a step's thrust is
        # the lag's output of the step before.
        total = [a + b for a, b in zip(total, y, strict=True)]
        y = cast(
            tuple[float, float, float],
            tuple(ca * (i + p) + cb * w for i, p, w in zip((0.0, 1.0, 0.0), prev_in, y, strict=True)),
        )
        prev_in = (0.0, 1.0, 0.0)
    return y, cast(tuple[float, float, float], tuple(x / substeps for x in total))
