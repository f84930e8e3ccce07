"""Figures of merit of a formation flight: I_a (Eq. 32), settle time, steady error."""

from __future__ import annotations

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
