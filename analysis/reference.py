"""The analytical reference flight: the stand-in for the paper's pure MATLAB simulation.

The model of the paper's "Analytical Modeling" section for each vehicle:
    q' = 1/2 q (x) [0, w]              (Eqs. 1-3, quaternion body FLU -> ENU)
    I w' = tau - w x (I w)             (Eqs. 4-5)
    r'' = f/m R e3 - g e3              (Eq. 6)
    [f; tau] = Gamma kf T              (Eqs. 7-10, 13-14; no motor lag, no drag)
integrated by 4th-order Runge-Kutta with a step of at most 0.002 s, the controllers
(controllers/cascade.py) sampled at the control rate with a zero-order hold. Each control
period (1/90 s) is split into n = ceil(period / 0.002) equal steps so that sampling
instants fall on step boundaries (1.85 ms at 90 Hz).

    python -m analysis.reference --law tracking --vehicles 3 --out DIR
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np

from aircraft import model as aircraft_model
from bridge import frames, trajectory
from bridge.frames import Mat3
from controllers import registry
from controllers.allocation import gamma_matrix
from controllers.cascade import LawFailure, tilt_deg
from controllers.fleet_loop import FleetLoop
from controllers.law import VehicleState
from controllers.sensors import SensorSuite, Truth
from controllers.step import VehicleStep
from sil import metrics, runfolder
from sil import scenario as scenario_mod

MAX_STEP_S = 0.002


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(N, 4) scalar-first unit quaternions -> (N, 3, 3) rotation matrices (body into world)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((q.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    return R


@dataclass
class RigidBodies:
    """N rigid bodies with state rows [r(3), v(3), q(4), w(3)] in ENU / FLU; mass (kg),
    inertia (kg m^2, body X, Y, Z) and drag area (m^2) per body, one row each; fixed once made."""

    mass: np.ndarray  # (N,)
    inertia: np.ndarray  # (N, 3)
    g: float
    drag_area: np.ndarray | float = 0.0  # (N,) m^2; 0 is the paper's model (no perturbations)
    air_density: float = 1.225
    wind_enu: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.has_drag = bool(np.any(self.drag_area))  # decided once: deriv runs 24 times a period

    def deriv(self, x: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        # Component by component on (N,) columns: numpy's cross and stack cost more than the
        # arithmetic on a few bodies, and these are the same operations in the same order.
        qw, qx, qy, qz = x[:, 6], x[:, 7], x[:, 8], x[:, 9]
        wx, wy, wz = x[:, 10], x[:, 11], x[:, 12]
        d = np.empty_like(x)
        d[:, 0:3] = x[:, 3:6]
        fm = wrench[:, 0] / self.mass  # along the body's z axis, R e3
        d[:, 3] = fm * (2 * (qx * qz + qw * qy))
        d[:, 4] = fm * (2 * (qy * qz - qw * qx))
        d[:, 5] = fm * (1 - 2 * (qx * qx + qy * qy))
        d[:, 5] -= self.g
        if self.has_drag:
            rel = x[:, 3:6] - self.wind_enu
            k = 0.5 * self.air_density * self.drag_area / self.mass
            d[:, 3:6] -= k[:, None] * np.linalg.norm(rel, axis=1)[:, None] * rel
        # q' = 1/2 q (x) [0, w]
        d[:, 6] = 0.5 * -np.add.reduce(x[:, 7:10] * x[:, 10:13], axis=1)
        d[:, 7] = 0.5 * (qw * wx + (qy * wz - qz * wy))
        d[:, 8] = 0.5 * (qw * wy + (qz * wx - qx * wz))
        d[:, 9] = 0.5 * (qw * wz + (qx * wy - qy * wx))
        # I w' = tau - w x (I w), I diagonal
        ix, iy, iz = self.inertia[:, 0], self.inertia[:, 1], self.inertia[:, 2]
        hx, hy, hz = wx * ix, wy * iy, wz * iz
        d[:, 10] = (wrench[:, 1] - (wy * hz - wz * hy)) / ix
        d[:, 11] = (wrench[:, 2] - (wz * hx - wx * hz)) / iy
        d[:, 12] = (wrench[:, 3] - (wx * hy - wy * hx)) / iz
        return d

    def rk4(self, x: np.ndarray, wrench: np.ndarray, h: float) -> np.ndarray:
        k1 = self.deriv(x, wrench)
        k2 = self.deriv(x + 0.5 * h * k1, wrench)
        k3 = self.deriv(x + 0.5 * h * k2, wrench)
        k4 = self.deriv(x + h * k3, wrench)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        q = x[:, 6:10]
        q /= np.sqrt(np.add.reduce(q * q, axis=1, keepdims=True))  # np.linalg.norm's own sum, without its checks
        return x


def _initial_state(sc: scenario_mod.Scenario, n: int) -> np.ndarray:
    x = np.zeros((n, 13))
    for i in range(n):
        x[i, 0:3] = sc.initial_position(i + 1)
        x[i, 6] = 1.0  # level, facing east (yaw 0 in ENU): the direction of flight
    return x


def fly(sc: scenario_mod.Scenario, drag: bool = False, rows: list | None = None) -> dict:
    """Fly the scenario in the analytical model; returns metrics and fills `rows` (CSV lines).

    Each vehicle is the scenario's own airframe, controlled by the same per-vehicle step as
    in the SIL (controllers/step.py), and hears what the SIL's links would deliver
    (controllers/fleet_loop.py): the vehicle it follows at the same period, exact."""
    n = sc.vehicles
    models = [aircraft_model.load(sc.airframe(i)) for i in range(1, n + 1)]
    width = aircraft_model.most_rotors(sc.airframes)
    period = 1.0 / sc.control_rate_hz
    sub = math.ceil(period / MAX_STEP_S - 1e-9)
    h = period / sub
    bodies = RigidBodies(
        np.array([m.mass_kg for m in models]),
        np.array([m.inertia_kgm2 for m in models]),
        models[0].world.g0_m_s2,
        drag_area=np.array([m.drag_area_m2 for m in models]) if drag else 0.0,
        wind_enu=np.array(sc.wind.velocity_enu()),
    )
    steps = [VehicleStep(i + 1, sc, models[i], motor_tau_s=0.0) for i in range(n)]  # this model has no motor lag
    # Vehicles of one airframe share one throttles -> wrench product (numpy does the same
    # arithmetic for a fleet of one airframe as for one vehicle at a time).
    groups: dict[str, list[int]] = {}
    for i, model in enumerate(models):
        groups.setdefault(model.name, []).append(i)
    group_mats = [
        (np.array(idx), gamma_matrix(models[idx[0]]).T * models[idx[0]].kf_n, len(models[idx[0]].rotors))
        for idx in groups.values()
    ]
    formation = sc.formation_model
    loop = FleetLoop(sc, steps)
    x = _initial_state(sc, n)
    # motor failures: (period from which the rotor gives nothing, vehicle index, rotor index)
    failures = [
        (round(at * sc.control_rate_hz), i, rotor - 1) for i in range(n) for at, rotor in sc.motor_failures_for(i + 1)
    ]
    # sensors: the same models as the SIL's sim nodes, fed with this model's state
    suites = [
        SensorSuite(sc.sensors_for(i + 1), sc.seed, i + 1, sc.control_rate_hz, sc.sensor_faults_for(i + 1))
        if sc.sensors_for(i + 1).active
        else None
        for i in range(n)
    ]
    sensing = any(suites)
    est_err: list[float] = []
    thrust_per_kg = bodies.g * np.ones(n)  # the specific force along body z the IMU felt: hover before the start
    w_before = x[:, 10:13].copy()  # the body rates at the period's start: the IMU reads the period's mean
    ts, ia = [], []
    tilt_max, f_min, f_max = 0.0, math.inf, -math.inf
    for k in range(sc.periods + 1):
        t = k * period
        R = quat_to_matrix(x[:, 6:10])
        throttles = np.zeros((n, width))
        total_err = 0.0
        states = [
            VehicleState(
                t,
                tuple(x[i, 0:3].tolist()),
                tuple(x[i, 3:6].tolist()),
                cast(Mat3, tuple(tuple(float(c) for c in row) for row in R[i])),
                tuple(x[i, 10:13].tolist()),
            )
            for i in range(n)
        ]
        readings = None
        if sensing:
            readings = [
                None
                if suite is None
                else suite.sample(
                    k,
                    Truth(
                        t,
                        s.r,
                        s.v,
                        s.R,
                        tuple((0.5 * (w_before[i] + x[i, 10:13])).tolist()),
                        _specific_force(s, float(thrust_per_kg[i]), bodies, i),
                    ),
                )
                for i, (suite, s) in enumerate(zip(suites, states, strict=True))
            ]
            w_before = x[:, 10:13].copy()
        results = loop.update(t, states, readings)  # hears as the SIL does (controllers/fleet_loop.py)
        for i, res in enumerate(results):
            s = states[i]
            est = steps[i].estimate
            if est is not None:
                est_err.append(math.dist(est.state.r, s.r))
            out = res.output
            throttles[i, : len(out.throttles)] = out.throttles
            err = math.dist(formation.desired(i + 1, t), s.r)
            total_err += err
            tilt_max = max(tilt_max, tilt_deg(s.R))
            f_min, f_max = min(f_min, out.f), max(f_max, out.f)
            if rows is not None:
                rows.append(_row(t, i + 1, s, out, res.ref.r, formation, width, None if est is None else est.state.r))
        ts.append(t)
        ia.append(total_err)
        if k == sc.periods:
            break
        for k_fail, i, j in failures:
            if k >= k_fail:
                throttles[i, j] = 0.0  # this model has no motor lag: the thrust goes at once
        wrench = np.empty((n, 4))
        for idx, gamma_kf, rotors in group_mats:
            wrench[idx] = throttles[idx, :rotors] @ gamma_kf
        thrust_per_kg = wrench[:, 0] / bodies.mass
        for _ in range(sub):
            x = bodies.rk4(x, wrench, h)
    t_arr, ia_arr = np.array(ts), np.array(ia)
    m = metrics.summary(t_arr, ia_arr, sc.settle_band_m, sc.steady_window_s)
    gains = steps[0].cascade.gains
    m.update(
        {
            "law": sc.law,
            "vehicles": n,
            "airframes": list(sc.airframes),
            "duration_s": sc.duration_s,
            "gains": gains.as_dict() if gains is not None else None,
            "max_tilt_deg": tilt_max,
            "thrust_min_n": f_min,
            "thrust_max_n": f_max,
            "rk4_step_s": h,
            "control_rate_hz": sc.control_rate_hz,
            "model": "analytical (paper Eqs. 1-9)",
            "drag": drag,
            "vehicle_events": [dict(e, vehicle=st.i) for st in steps for e in st.events]
            + [dict(e, vehicle=i + 1) for i, su in enumerate(suites) if su is not None for e in su.events],
            "estimator": sc.estimator,
        }
    )
    if est_err:
        e = np.array(est_err)
        m["estimation_error_rms_m"] = float(np.sqrt(np.mean(e * e)))
        m["estimation_error_max_m"] = float(np.max(e))
    return m


def _specific_force(s: VehicleState, thrust_per_kg: float, bodies: RigidBodies, i: int) -> tuple[float, float, float]:
    """What vehicle i's accelerometer feels, m/s^2 body FLU: the thrust along body z (that of
    the period before), and the drag when this model has it."""
    if not bodies.has_drag:
        return (0.0, 0.0, thrust_per_kg)
    rel = np.array(s.v) - bodies.wind_enu
    area = bodies.drag_area[i] if isinstance(bodies.drag_area, np.ndarray) else bodies.drag_area
    a = -0.5 * bodies.air_density * area / bodies.mass[i] * np.linalg.norm(rel) * rel
    b = np.array(s.R).T @ a
    return (float(b[0]), float(b[1]), thrust_per_kg + float(b[2]))


def _row(t, vehicle, s: VehicleState, out, r_d, formation, width: int, estimate=None) -> str:
    """A trajectory.csv line, derived the same way as the SIL's rows."""
    euler = frames.matrix_ned_to_euler(frames.attitude_enu_to_ned(s.R))
    return trajectory.format_row(
        trajectory.derive(
            (t, vehicle, *s.r, *s.v, *euler, *s.w, *out.throttles, out.f, *r_d), formation, width, estimate=estimate
        )
    )


def ramp_lag(traj: dict, sc: scenario_mod.Scenario, window_s: float = 5.0) -> dict[int, float]:
    """Mean along-track lag (m) of each vehicle behind its desired slot over the last window_s:
    the slot error along the leader's direction of travel."""
    f = sc.formation_model
    lags = {}
    t_end = traj["t_s"].max()
    for v in np.unique(traj["vehicle"]).astype(int):
        sel = (traj["vehicle"] == v) & (traj["t_s"] >= t_end - window_s + 1e-9)
        along = []
        for t, x, y, z in zip(
            traj["t_s"][sel], traj["x_east_m"][sel], traj["y_north_m"][sel], traj["z_up_m"][sel], strict=True
        ):
            d, p = f.desired(int(v), float(t)), f.leader(float(t))
            speed = math.hypot(p.v[0], p.v[1], p.v[2])
            along.append(
                0.0 if speed == 0 else ((d[0] - x) * p.v[0] + (d[1] - y) * p.v[1] + (d[2] - z) * p.v[2]) / speed
            )
        lags[int(v)] = float(np.mean(along))
    return lags


def run(
    out: str | Path,
    law: str | None = "tracking",
    vehicles: int | None = 3,
    scenario: str | Path | None = None,
    duration_s: float | None = None,
    drag: bool = False,
    vehicle: str | None = None,
    motor_failures=(),
) -> dict:
    """Fly the reference, write out/metrics.json and out/trajectory.csv; return the metrics.
    law, vehicles and vehicle (the fleet's airframe) override the scenario's when given;
    motor_failures ("V:R@T" or (V, R, T)) add to its events."""
    sc = scenario_mod.load(scenario or scenario_mod.DEFAULT_SCENARIO)
    sc = scenario_mod.with_overrides(
        sc,
        duration_s=duration_s,
        law=law,
        vehicles=vehicles,
        vehicle=vehicle,
        motor_failures=scenario_mod.motor_failure_options(motor_failures),
    )
    out = runfolder.make(Path(out))
    rows: list[str] = []
    m = fly(sc, rows=rows, drag=drag)
    (out / "trajectory.csv").write_text(trajectory.header(aircraft_model.most_rotors(sc.airframes)) + "".join(rows))
    traj = trajectory.read(out / "trajectory.csv")
    m.update(metrics.min_separation(traj))
    m["per_vehicle"] = metrics.slot_errors(traj, sc.steady_window_s)
    events = m.pop("vehicle_events")
    m["events"] = runfolder.fleet_events(events, sc)
    injected = [
        {"motor_failures": [{"t_s": at, "rotor": r} for at, r in sc.motor_failures_for(i)]}
        for i in range(1, sc.vehicles + 1)
    ]
    heard = [{"events": [e for e in events if e["vehicle"] == i]} for i in range(1, sc.vehicles + 1)]
    m["motor_failures"] = [
        runfolder.after_failure(f, traj, sc.settle_band_m) for f in runfolder.motor_failures(injected, heard)
    ]
    m["crashes"] = [e for e in m["events"] if e["event"] == "crash"] + runfolder.collisions(traj, sc)
    m["checks"] = [
        {"name": n, "text": txt, "ok": ok}
        for n, txt, ok in runfolder.check(dict(m, flown_s=sc.duration_s, link_loss_total=0), sc.expect)
    ]
    m["ramp_lag_m"] = {str(k): v for k, v in ramp_lag(traj, sc).items()}
    g = m["gains"]
    speed = math.hypot(*sc.formation_model.leader(0.0).v)
    m["ramp_lag_predicted_m"] = g["k4"] * speed / g["k3"] if g else None
    (out / "metrics.json").write_text(json.dumps(m, indent=2, sort_keys=True) + "\n")
    return m


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.reference", description=__doc__.splitlines()[0])
    p.add_argument(
        "--law",
        default=None,
        metavar="LAW",
        help=f"position law: {', '.join(registry.names())}, or module:Class (default: the scenario's)",
    )
    p.add_argument("--vehicles", type=int, default=None, help="fleet size (default: the scenario's)")
    p.add_argument(
        "--vehicle",
        default=None,
        metavar="AIRFRAME",
        help=f"airframe of the whole fleet: {', '.join(aircraft_model.airframes())} (default: the scenario's)",
    )
    p.add_argument("--scenario", default=None, help="scenario TOML (default: the paper's triangle)")
    p.add_argument("--duration", type=float, default=None, help="flight time, s")
    p.add_argument("--drag", action="store_true", help="add the vehicle's isotropic drag (and the scenario's wind)")
    p.add_argument(
        "--motor-failure",
        action="append",
        default=[],
        metavar="V:R@T",
        help="vehicle V's rotor R gives no thrust from T s on (at once: this model has no motor lag)",
    )
    p.add_argument("--out", required=True, help="output folder")
    a = p.parse_args(argv)
    try:
        m = run(a.out, a.law, a.vehicles, a.scenario, a.duration, a.drag, a.vehicle, a.motor_failure)
    except (scenario_mod.ScenarioError, runfolder.RunFolderError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except LawFailure as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    settle = "never" if m["settle_time_s"] is None else f"{m['settle_time_s']:.2f} s"
    print(
        f"law={m['law']} vehicles={m['vehicles']} steady_error={m['steady_error_m']:.4f} m "
        f"settle_time={settle} max_tilt={m['max_tilt_deg']:.1f} deg "
        f"thrust=[{m['thrust_min_n']:.1f}, {m['thrust_max_n']:.1f}] N -> {a.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
