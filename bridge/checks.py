"""Checks of user-given fields whose errors name the field (scenarios, paths, options)."""

from __future__ import annotations

import math


def number(
    where: str, value, *, minimum: float | None = None, positive: bool = False, error: type[Exception] = ValueError
) -> float:
    """value as a float, if it is a finite number (not a bool) within the bounds; else
    error("<where> must be ...") naming what it accepts and what it got."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise error(f"{where} must be a finite number, got {value!r}")
    if positive and not value > 0:
        raise error(f"{where} must be > 0, got {value!r}")
    if minimum is not None and value < minimum:
        raise error(f"{where} must be >= {minimum}, got {value!r}")
    return float(value)


def points(where: str, value, *, error: type[Exception] = ValueError) -> tuple[tuple[float, float, float], ...]:
    """A non-empty list of [x, y, z] points (m), each coordinate a finite number; else
    error naming the field, or the point, that is wrong."""
    if not isinstance(value, list) or not value:
        raise error(f"{where} must be a non-empty list of [x, y, z] in m, got {value!r}")
    out: list[tuple[float, float, float]] = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 3:
            raise error(f"{where}[{i}] must be [x, y, z] in m, got {p!r}")
        x, y, z = (number(f"{where}[{i}]", c, error=error) for c in p)
        out.append((x, y, z))
    return tuple(out)
