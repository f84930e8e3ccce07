"""Figures of merit of a formation flight: I_a (Eq. 32), settle time, steady error."""

from __future__ import annotations

import math

import numpy as np


def settle_time(t: np.ndarray, ia: np.ndarray, band_m: float = 0.05) -> float:
    """First time (s) after which I_a stays below band_m; inf if it never settles."""
    if len(t) == 0:
        return float("inf")
    above = np.nonzero(ia >= band_m)[0]
    if len(above) == 0:
        return float(t[0])
    last = above[-1]
    return float("inf") if last == len(t) - 1 else float(t[last + 1])


def steady_error(t: np.ndarray, ia: np.ndarray, window_s: float = 5.0) -> float:
    """Largest I_a (m) over the last window_s seconds of flight."""
    if len(t) == 0:
        return float("nan")
    return float(np.max(ia[t >= t[-1] - window_s + 1e-9]))


def summary(t: np.ndarray, ia: np.ndarray, band_m: float, window_s: float) -> dict:
    """The metrics.json figures; a flight that never settles has settle_time_s None (JSON null)."""
    settle = settle_time(t, ia, band_m)
    return {
        "steady_error_m": steady_error(t, ia, window_s),
        "settle_time_s": settle if np.isfinite(settle) else None,
        "settle_band_m": band_m,
        "steady_window_s": window_s,
    }


def _positions(traj: dict[str, np.ndarray]):
    """(vehicles, times in us, positions (N, T, 3) m ENU) at the times every vehicle has a row."""
    vehicles = np.unique(traj["vehicle"]).astype(int)
    keys = np.round(traj["t_s"] * 1e6).astype(np.int64)
    pos, common = {}, None
    for v in vehicles:
        sel = traj["vehicle"] == v
        pos[v] = dict(
            zip(
                keys[sel].tolist(),
                np.column_stack([traj["x_east_m"][sel], traj["y_north_m"][sel], traj["z_up_m"][sel]]),
                strict=True,
            )
        )
        common = set(pos[v]) if common is None else common & set(pos[v])
    times = np.array(sorted(common or ()), dtype=np.int64)
    if len(vehicles) < 2 or len(times) == 0:
        return vehicles, times, None
    return vehicles, times, np.stack([np.array([pos[v][k] for k in times.tolist()]) for v in vehicles])


def min_separation(traj: dict[str, np.ndarray]) -> dict:
    """The closest any two vehicles came (m, 3-D), which two and when, from trajectory
    columns; None values for a fleet of one."""
    vehicles, times, stack = _positions(traj)
    if stack is None:
        return {"min_separation_m": None, "min_separation_pair": None, "min_separation_t_s": None}
    best: tuple[float, list[int] | None, float | None] = (np.inf, None, None)
    for a in range(len(vehicles)):
        d = np.linalg.norm(stack[a + 1 :] - stack[a], axis=2)  # (N - a - 1, T)
        if d.size == 0:
            continue
        j, k = np.unravel_index(np.argmin(d), d.shape)
        if d[j, k] < best[0]:
            best = (float(d[j, k]), [int(vehicles[a]), int(vehicles[a + 1 + j])], float(times[k] / 1e6))
    return {"min_separation_m": best[0], "min_separation_pair": best[1], "min_separation_t_s": best[2]}


def collisions(traj: dict[str, np.ndarray], size_m: dict[int, float]) -> list[dict]:
    """A crash event for each pair of vehicles whose centres came closer than the sum of their
    sizes (`size_m`: vehicle -> its radius seen from above, m; aircraft/model.py size_m), at the
    first time they did: vehicle-vehicle contact is a crash."""
    vehicles, times, stack = _positions(traj)
    if stack is None:
        return []
    out = []
    for a in range(len(vehicles)):
        for b in range(a + 1, len(vehicles)):
            va, vb = int(vehicles[a]), int(vehicles[b])
            need = size_m[va] + size_m[vb]
            d = np.linalg.norm(stack[b] - stack[a], axis=1)
            hit = np.flatnonzero(d < need)
            if len(hit):
                k = int(hit[0])
                out.append(
                    {
                        "t_s": float(times[k] / 1e6),
                        "event": "crash",
                        "vehicle": va,
                        "with": vb,
                        "why": f"touched vehicle {vb}: centres {d[k]:.2f} m apart, closer than the "
                        f"{need:.2f} m of their sizes",
                    }
                )
    return sorted(out, key=lambda c: c["t_s"])


def slot_errors(traj: dict[str, np.ndarray], window_s: float) -> list[dict]:
    """Each vehicle's slot error (m): the last, the largest over the last window_s (steady)
    and the largest of the whole flight (peak)."""
    out = []
    t_end = float(traj["t_s"].max()) if len(traj["t_s"]) else 0.0
    for v in np.unique(traj["vehicle"]).astype(int):
        sel = traj["vehicle"] == v
        err, t = traj["slot_error_m"][sel], traj["t_s"][sel]
        late = t >= t_end - window_s + 1e-9
        out.append(
            {
                "vehicle": int(v),
                "final_slot_error_m": float(err[-1]),
                "steady_slot_error_m": float(err[late].max()),
                "peak_slot_error_m": float(err.max()),
            }
        )
    return out


def furthest_from_slots(final_errors: dict[int, float], limit: int) -> list[int]:
    """The vehicles a figure or a table shows of a fleet, in order: all of them up to `limit`;
    beyond, the leader (the first) and the limit - 1 followers with the largest final slot
    error (m; ties in vehicle order)."""
    vehicles = sorted(final_errors)
    if len(vehicles) <= limit:
        return vehicles
    followers = sorted(vehicles[1:], key=lambda v: -final_errors[v])[: limit - 1]
    return sorted([vehicles[0], *followers])


# --- what the vehicles knew: the estimators' errors and consistency -------------------------

NEES_DOF = 3  # the NEES is of the position estimate: three degrees of freedom


def chi2_cdf(x: float, dof: int) -> float:
    """P(X <= x) for X chi-square with `dof` degrees of freedom (the regularised lower
    incomplete gamma function, by its series; exact to about 1e-12 for the sizes used here)."""
    if x <= 0:
        return 0.0
    a, z = dof / 2.0, x / 2.0
    if z > a + 40.0 * math.sqrt(a) + 40.0:
        return 1.0
    term = total = 1.0 / a
    n = 0
    while term > total * 1e-15:
        n += 1
        term *= z / (a + n)
        total += term
    return math.exp(-z + a * math.log(z) - math.lgamma(a)) * total


def chi2_quantile(p: float, dof: int) -> float:
    """x with chi2_cdf(x, dof) = p (by bisection)."""
    lo, hi = 0.0, max(10.0, dof + 20.0 * math.sqrt(dof))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if chi2_cdf(mid, dof) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def nees_band(samples: int, dof: int = NEES_DOF, p: float = 0.95) -> tuple[float, float]:
    """The two-sided p band of the mean of `samples` independent NEES values of `dof`
    degrees of freedom: (chi2(samples * dof) quantiles) / samples."""
    k = samples * dof
    return (chi2_quantile((1 - p) / 2, k) / samples, chi2_quantile((1 + p) / 2, k) / samples)


def estimation(traj: dict[str, np.ndarray]) -> dict:
    """The estimates' true errors (m) and position NEES, overall and per vehicle; {} when no
    vehicle estimated (the truth profile). `nees_at_s`: each vehicle's NEES at every whole
    second, for a sweep's test across flights (analysis/sweep.py)."""
    err = traj.get("estimation_error_m")
    if err is None or not np.any(np.isfinite(err)):
        return {}
    nees, t, vehicle = traj["nees"], traj["t_s"], traj["vehicle"]
    ok = np.isfinite(err)
    lo, hi = chi2_quantile(0.025, NEES_DOF), chi2_quantile(0.975, NEES_DOF)
    per = []
    for v in np.unique(vehicle[ok]).astype(int):
        sel = ok & (vehicle == v)
        e, n = err[sel], nees[sel]
        whole = np.abs(t[sel] - np.round(t[sel])) < 1e-6
        per.append(
            {
                "vehicle": int(v),
                "estimation_error_rms_m": float(np.sqrt(np.mean(e * e))),
                "estimation_error_max_m": float(np.max(e)),
                "nees_mean": float(np.mean(n)),
                "nees_at_s": [round(float(x), 4) for x in n[whole]],
            }
        )
    e, n = err[ok], nees[ok]
    return {
        "estimation_error_rms_m": float(np.sqrt(np.mean(e * e))),
        "estimation_error_max_m": float(np.max(e)),
        "nees": {
            "dof": NEES_DOF,
            "mean": float(np.mean(n)),
            "inside_95_fraction": float(np.mean((n >= lo) & (n <= hi))),
            "band_95_one_sample": [lo, hi],
        },
        "per_vehicle": per,
    }
