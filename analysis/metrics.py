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
