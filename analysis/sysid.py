"""Identify kf, ktau, I1, I2, I3 of a simulated airframe through the SIL, as the paper did
through X-Plane ("Parameter Estimation", Table 1).

    python -m analysis.sysid [--vehicle gyro200_x8|iris] --json FILE

A sim node is started and flown over its UDP link only: the data are the states it sends
(DATA records 16, 17, 21) and the throttles this tool commanded. Known, as in the paper:
the mass (2.132 kg for the X8), g = 9.796 m/s^2 and the rotor layout (the structure of
Gamma, the arms). Unknown, and not read from anywhere: kf, ktau, I1, I2, I3 and the motor
lag. The hover controller runs on priors 21-28 % off the airframe's declared values so that
nothing leaks in; the estimates are then set beside the declared values (for the X8, the
paper's Table 1).

Experiments, as the paper's, 20 s each, in one flight: (A) a random excitation added to
rotor 1's throttle; (B1..B3) a random excitation added to the roll, pitch and yaw attitude
command in turn (during yaw, smaller roll and pitch excitations too, so that the Euler
cross-coupling terms that separate I3 from ktau are excited).

Least squares (Eq. 17) on these measurement models, per control period of length T, with
Ubar_j the period-average of rotor j's motor output: a first-order lag (time constant
tau_m) of the commanded throttle, held over the period and applied after a small delay
delta (the simulator's own discrete stepping):
    m (dvz/T + g)  = kf * v3 * sum_j Ubar_j                                      -> kf
    I1 dw1/T + (I3 - I2) w2 w3 = kf sum_j  y_j Ubar_j
    I2 dw2/T + (I1 - I3) w3 w1 = kf sum_j -x_j Ubar_j                            -> I1, I2, I3, ktau
    I3 dw3/T + (I2 - I1) w1 w2 = ktau sum_j s_j Ubar_j                              (together)
(tau_m, delta) minimise the residual of the roll and pitch fits: the motor lag is
part of the model, because ignoring it biases kf and the inertias (by 10 % and more).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from aircraft import model as aircraft_model
from bridge import netio
from controllers.attitude import desired_attitude
from controllers.cascade import VehicleController
from controllers.law import LawInput, Reference, ThrustCommand, VehicleState
from nodes.simlink import SimLink
from sil.fleet import Fleet

HOVER = Reference((0.0, 0.0, 2.0))  # where the identification flights hover, m ENU

TABLE1 = {"kf": 28.0269, "ktau": 0.3869, "I1": 0.0628, "I2": 0.0762, "I3": 0.1014}  # the paper's, the X8's
UNITS = {"kf": "N", "ktau": "N m", "I1": "kg m^2", "I2": "kg m^2", "I3": "kg m^2"}
# Wrong on purpose (21-28 %): the hover loop must not know the answer. Factors on the declared
# values (for the X8 these are the priors 22.0 N, 0.30 N m, 0.08 / 0.06 / 0.13 kg m^2).
PRIOR_FACTORS: dict[str, Any] = {
    "kf": 22.0 / 28.0269,
    "ktau": 0.30 / 0.3869,
    "inertia": (0.08 / 0.0628, 0.06 / 0.0762, 0.13 / 0.1014),
}
RATE_HZ = 90.0
PHASE_S = 20.0
SETTLE_S = 1.0  # data of the first second of each phase are not used (transients)


def _mat_mul(a, b):
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))


def _rot(axis: int, angle: float):
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        return ((1, 0, 0), (0, c, -s), (0, s, c))
    if axis == 1:
        return ((c, 0, s), (0, 1, 0), (-s, 0, c))
    return ((c, -s, 0), (s, c, 0), (0, 0, 1))


class _Excitation:
    """Random steps (seeded), held for a random number of frames."""

    def __init__(self, rng: np.random.Generator, amplitude: float, hold=(6, 30)):
        self.rng, self.amp, self.hold = rng, amplitude, hold
        self.value, self.left = 0.0, 0

    def __call__(self) -> float:
        if self.left <= 0:
            self.value = float(self.rng.uniform(-self.amp, self.amp))
            self.left = int(self.rng.integers(*self.hold))
        self.left -= 1
        return self.value


def declared(model: aircraft_model.VehicleModel) -> dict[str, float]:
    """The airframe's own values of what is identified (its XML's)."""
    i1, i2, i3 = model.inertia_kgm2
    return {"kf": model.kf_n, "ktau": model.ktau_nm, "I1": i1, "I2": i2, "I3": i3}


def priors(model: aircraft_model.VehicleModel) -> aircraft_model.VehicleModel:
    """The model the hover loop flies on: kf, ktau and inertia off by PRIOR_FACTORS."""
    return dataclasses.replace(
        model,
        kf_n=model.kf_n * PRIOR_FACTORS["kf"],
        ktau_nm=model.ktau_nm * PRIOR_FACTORS["ktau"],
        inertia_kgm2=tuple(i * f for i, f in zip(model.inertia_kgm2, PRIOR_FACTORS["inertia"], strict=True)),
    )


def fly_experiments(link: SimLink, seed: int = 1, vehicle: str = aircraft_model.DEFAULT_VEHICLE) -> dict[str, Any]:
    """Fly phases A, B1, B2, B3 in lockstep; return per-frame data (states, commanded throttles)."""
    known = aircraft_model.load(vehicle)  # used for m, g and the rotor layout only
    n_rotors = len(known.rotors)
    ctrl = VehicleController(priors(known), law="tracking", control_rate_hz=RATE_HZ)
    # How far the yaw phase swings the heading: an airframe whose ktau and I3 are only told
    # apart by the Euler coupling (I1 = I2, as the Iris) needs a larger swing (its control.toml).
    yaw_deg = known.spec.get("identification", {}).get("yaw_excitation_deg", 45.0)
    rng = np.random.default_rng(seed)
    phases = [
        ("A", {"rotor1": _Excitation(rng, 0.03)}),
        ("B1", {"roll": _Excitation(rng, math.radians(12))}),
        ("B2", {"pitch": _Excitation(rng, math.radians(12))}),
        (
            "B3",
            {
                "yaw": _Excitation(rng, math.radians(yaw_deg), hold=(20, 60)),
                "roll": _Excitation(rng, math.radians(6)),
                "pitch": _Excitation(rng, math.radians(6)),
            },
        ),
    ]
    n_phase = int(PHASE_S * RATE_HZ)
    rows, phase_of = [], []
    link.subscribe()
    k = 0
    for p_index, (_name, exc) in enumerate(phases):
        for _ in range(n_phase):
            s = link.state_for(k)
            R = s.R
            cmd = ctrl.law.update(LawInput(s.t, ctrl.dt, VehicleState(s.t, s.r, s.v, R, s.w), HOVER, (), 1))
            assert isinstance(cmd, ThrustCommand)  # the project's tracking law answers in thrust
            f, v = cmd
            rd = desired_attitude(v, exc["yaw"]() if "yaw" in exc else 0.0)
            for axis, key in ((0, "roll"), (1, "pitch")):
                if key in exc:
                    rd = _mat_mul(rd, _rot(axis, exc[key]()))
            tau = ctrl.attitude.torque_to(R, s.w, rd)
            thr = list(ctrl.mixer.throttles(f, tau))
            if "rotor1" in exc:
                thr[0] = min(1.0, max(0.0, thr[0] + exc["rotor1"]()))
            link.send_throttles(k, thr)
            # What the sim applies: the float32 on the wire.
            rows.append([s.t, *s.v, *s.w, R[2][2], *np.asarray(thr, dtype=np.float32).astype(float)])
            phase_of.append(p_index)
            k += 1
    data = np.array(rows)
    return {
        "t": data[:, 0],
        "v": data[:, 1:4],
        "w": data[:, 4:7],
        "v3": data[:, 7],
        "u": data[:, 8 : 8 + n_rotors],
        "phase": np.array(phase_of),
        "airframe": known.name,
    }


def _lagged_average(u: np.ndarray, tau: float, delay: float, period: float) -> np.ndarray:
    """Period-average of a first-order lag (time constant tau) driven by the commands u,
    each held over its period and applied `delay` s late (|delay| < period; negative: early).

    Exact for that continuous model: within a period the input changes once, at the delay.
    Columns of u are filtered independently (the lag is linear and the same for every rotor).
    """
    if delay >= 0:
        first, second = np.vstack([u[:1], u[:-1]]), u
        h1, h2 = delay, period - delay
    else:
        first, second = u, np.vstack([u[1:], u[-1:]])
        h1, h2 = period + delay, -delay
    e1, e2 = math.exp(-h1 / tau), math.exp(-h2 / tau)
    g1, g2 = tau * (1.0 - e1), tau * (1.0 - e2)
    out = np.empty_like(u)
    a_cols, b_cols = first.T.tolist(), second.T.tolist()
    for j in range(u.shape[1]):
        a, b = a_cols[j], b_cols[j]
        x = a[0]
        col = [0.0] * len(a)
        for k in range(len(a)):
            ak, bk = a[k], b[k]
            acc = ak * h1 + (x - ak) * g1
            x = ak + (x - ak) * e1
            acc += bk * h2 + (x - bk) * g2
            x = bk + (x - bk) * e2
            col[k] = acc / period
        out[:, j] = col
    return out


def _lstsq(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Eq. 17: theta = (X^T X)^-1 X^T y, with the residual sum of squares."""
    theta, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ theta
    return theta, float(r @ r)


def estimate(data: dict, model: aircraft_model.VehicleModel | None = None) -> dict:
    """Least-squares estimates of kf, ktau, I1, I2, I3 and the motor lag from flight data."""
    known = model or aircraft_model.load(data.get("airframe", aircraft_model.DEFAULT_VEHICLE))
    m, g = known.mass_kg, known.world.g0_m_s2
    period = 1.0 / RATE_HZ
    # Rotor layout (known): columns map throttles to sum T, roll arm, pitch arm, spin sign.
    layout = np.array([[1.0, r.position_m[1], -r.position_m[0], r.spin] for r in known.rotors])
    v, w, v3, u, phase = data["v"], data["w"], data["v3"], data["u"], data["phase"]
    combos = u @ layout  # the lag is linear: filter the four combinations, not every rotor
    frame_in_phase = np.arange(len(u)) % int(PHASE_S * RATE_HZ)
    use = (frame_in_phase[:-1] >= SETTLE_S * RATE_HZ) & (phase[:-1] == phase[1:])
    dvz = (v[1:, 2] - v[:-1, 2])[use] / period
    dw = ((w[1:] - w[:-1]) / period)[use]
    wm = (0.5 * (w[1:] + w[:-1]))[use]
    v3m = (0.5 * (v3[1:] + v3[:-1]))[use]
    lift = m * (dvz + g)  # measured total thrust times v3
    p23, p31, p12 = wm[:, 1] * wm[:, 2], wm[:, 2] * wm[:, 0], wm[:, 0] * wm[:, 1]

    def regressors(tau: float, delay: float):
        ub = _lagged_average(combos, tau, delay, period)[:-1][use]
        (kf,), r_kf = _lstsq((v3m * ub[:, 0])[:, None], lift)
        return ub, kf, r_kf

    def cost(tau: float, delay: float) -> float:
        # The roll and pitch fits decide the lag: they are fast, so the lag shapes them. The
        # vertical fit is nearly blind to it, and its residual (model error about 0.4 %) would
        # only flatten the optimum.
        ub, kf, _ = regressors(tau, delay)
        _, r1 = _lstsq(np.column_stack([kf * ub[:, 1], p23]), dw[:, 0])
        _, r2 = _lstsq(np.column_stack([kf * ub[:, 2], p31]), dw[:, 1])
        return r1 / (dw[:, 0] @ dw[:, 0]) + r2 / (dw[:, 1] @ dw[:, 1])

    tau, delay = 0.03, 0.0
    for _ in range(6):  # coordinate descent along a shallow diagonal valley
        tau = _golden(lambda x, d=delay: cost(x, d), 0.002, 0.15)  # bound now: each search holds the other fixed
        delay = _golden(lambda x, t=tau: cost(t, x), -0.45 * period, 0.45 * period)
    ub, kf, _ = regressors(tau, delay)
    # Euler's equations, linear in (I1, I2, I3, ktau), solved together:
    #   I1 dw1 + (I3 - I2) w2 w3 = kf u1,  I2 dw2 + (I1 - I3) w3 w1 = kf u2,
    #   I3 dw3 + (I2 - I1) w1 w2 - ktau u3 = 0
    zero = np.zeros(len(p23))
    blocks = [
        (np.column_stack([dw[:, 0], -p23, p23, zero]), kf * ub[:, 1]),
        (np.column_stack([p31, dw[:, 1], -p31, zero]), kf * ub[:, 2]),
        (np.column_stack([-p12, p12, dw[:, 2], -ub[:, 3]]), zero),
    ]
    A = np.vstack([X / math.sqrt(np.mean(X**2)) for X, _ in blocks])
    b = np.concatenate([y / math.sqrt(np.mean(X**2)) for X, y in blocks])
    (i1, i2, i3, ktau), _ = _lstsq(A, b)
    return {
        "kf": kf,
        "ktau": ktau,
        "I1": i1,
        "I2": i2,
        "I3": i3,
        "motor_tau_s": tau,
        "motor_delay_s": delay,
        "samples": int(np.sum(use)),
    }


def _golden(f, a: float, b: float, tol: float = 1e-6) -> float:
    phi = (math.sqrt(5) - 1) / 2
    c, d = b - phi * (b - a), a + phi * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - phi * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + phi * (b - a)
            fd = f(d)
    return (a + b) / 2


def fly(seed: int = 1, vehicle: str = aircraft_model.DEFAULT_VEHICLE) -> dict[str, Any]:
    """Start a sim node of the airframe, fly the experiments over its UDP link, stop it; the flight data."""
    with tempfile.TemporaryDirectory(prefix="sysid-") as logs:
        fleet = Fleet(Path(logs))
        sock = None
        try:
            sim = fleet.start(
                "sim 1",
                "nodes.simnode",
                ["--port", "0", "--announce", "--lockstep", "--initial=0,0,2", "--airframe", vehicle],
                same_layout=True,
                batch=True,
            )
            fleet.wait_ready([sim])
            sock = netio.udp_socket("127.0.0.1", 0)
            return fly_experiments(SimLink(sock, sim.at, RATE_HZ, who="sysid"), seed, vehicle)
        finally:
            if sock is not None:
                sock.close()
            fleet.stop()


def run(seed: int = 1, vehicle: str = aircraft_model.DEFAULT_VEHICLE) -> dict:
    """The estimates of one identification flight of the airframe."""
    return estimate(fly(seed, vehicle))


def table(est: dict, vehicle: str = aircraft_model.DEFAULT_VEHICLE) -> dict:
    """Each estimate beside the airframe's declared value; for the X8 also the paper's Table 1."""
    model = aircraft_model.load(vehicle)
    out = {}
    for k, v in declared(model).items():
        row = {"estimate": est[k], "declared": v, "unit": UNITS[k], "rel_error": (est[k] - v) / v}
        if vehicle == aircraft_model.DEFAULT_VEHICLE:
            row["table1"] = TABLE1[k]
        out[k] = row
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.sysid", description="Identify Table 1 through the SIL.")
    p.add_argument("--json", default=None, help="write the estimates here")
    p.add_argument("--seed", type=int, default=1, help="seed of the excitation signals")
    p.add_argument(
        "--vehicle",
        default=aircraft_model.DEFAULT_VEHICLE,
        metavar="AIRFRAME",
        help=f"the airframe to identify: {', '.join(aircraft_model.airframes())} (default %(default)s)",
    )
    a = p.parse_args(argv)
    if a.vehicle not in aircraft_model.airframes():
        print(
            f"error: --vehicle: no airframe {a.vehicle!r} (the airframes are {', '.join(aircraft_model.airframes())})",
            file=sys.stderr,
        )
        return 2
    est = run(a.seed, a.vehicle)
    tab = table(est, a.vehicle)
    print(
        f"airframe {a.vehicle}"
        + (" (declared = the paper's Table 1)" if a.vehicle == aircraft_model.DEFAULT_VEHICLE else "")
    )
    print(f"{'':6} {'declared':>10} {'identified':>12} {'error':>8}")
    for k, row in tab.items():
        print(
            f"{k:6} {row['declared']:>10.4f} {row['estimate']:>12.4f} {100 * row['rel_error']:>7.2f} %  {row['unit']}"
        )
    print(
        f"motor lag: time constant {1e3 * est['motor_tau_s']:.1f} ms, delay {1e3 * est['motor_delay_s']:.1f} ms "
        f"({est['samples']} samples)"
    )
    if a.json:
        model = aircraft_model.load(a.vehicle)
        out = dict(
            tab,
            airframe=a.vehicle,
            motor_tau_s={"estimate": est["motor_tau_s"], "declared": model.motor_tau_s, "unit": "s"},
            motor_delay_s={"estimate": est["motor_delay_s"], "unit": "s"},
        )
        Path(a.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
