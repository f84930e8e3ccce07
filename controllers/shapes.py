"""Formation shapes: each vehicle's slot, as (forward, left, up) in m from the leader (pure code).

In the leader's frame the slots turn with the leader's heading; in the world frame
(forward, left, up) are read as (east, north, up) and never turn. Vehicle 1 leads and its
slot is (0, 0, 0). Shapes are scaled by eta (longitudinal spacing, m) and gamma (lateral):

- `v`: the paper's triangle, extended row by row: row k holds vehicles 2k and 2k+1 at
  (-k eta, -k gamma) and (-k eta, +k gamma) (so vehicle 2 is on the right, 3 on the left);
- `line`: abreast, alternately right and left: (0, -k gamma), (0, +k gamma);
- `column`: one behind the other, (-(i - 1) eta, 0);
- `diamond`: (-eta, +gamma), (-eta, -gamma), (-2 eta, 0), then the same again behind;
- `ring`: the followers evenly on an ellipse of semi-axes eta (forward) and gamma (lateral)
  around the leader, the first straight behind it;
- `grid`: ceil(sqrt(N)) columns gamma apart, rows eta apart, the leader front left;
- `custom`: `slots_m = [[forward, left, up], ...]`, one for each of vehicles 2..N.
"""

from __future__ import annotations

import math

from bridge.frames import Vec3

SHAPES = ("v", "line", "column", "diamond", "ring", "grid", "custom")


class ShapeError(ValueError):
    """A shape cannot place the fleet; the message names the field."""


def slots(shape: str, vehicles: int, eta_m: float, gamma_m: float, custom=()) -> tuple[Vec3, ...]:
    """The slot of every vehicle 1..N (index 0 is the leader's, (0, 0, 0))."""
    if shape not in SHAPES:
        raise ShapeError(f"[formation] shape must be one of {', '.join(SHAPES)}, got {shape!r}")
    out: list[Vec3] = [(0.0, 0.0, 0.0)]
    n = vehicles
    if shape == "custom":
        if len(custom) < n - 1:
            raise ShapeError(f"[formation] slots_m has {len(custom)} slots for {n - 1} followers")
        return tuple(out + [tuple(float(c) for c in s) for s in custom[:n - 1]])  # type: ignore[misc]
    for i in range(2, n + 1):
        if shape == "v":
            row = i // 2
            side = -1.0 if i % 2 == 0 else 1.0
            out.append((-row * eta_m, side * row * gamma_m, 0.0))
        elif shape == "line":
            k = i // 2
            out.append((0.0, (-1.0 if i % 2 == 0 else 1.0) * k * gamma_m, 0.0))
        elif shape == "column":
            out.append((-(i - 1) * eta_m, 0.0, 0.0))
        elif shape == "diamond":
            block, j = divmod(i - 2, 3)
            x0 = -2.0 * block * eta_m
            out.append(((x0 - eta_m, gamma_m, 0.0), (x0 - eta_m, -gamma_m, 0.0), (x0 - 2 * eta_m, 0.0, 0.0))[j])
        elif shape == "ring":
            ang = math.pi + 2.0 * math.pi * (i - 2) / (n - 1)
            out.append((eta_m * math.cos(ang), gamma_m * math.sin(ang), 0.0))
        else:  # grid
            cols = math.ceil(math.sqrt(n))
            row, col = divmod(i - 1, cols)
            out.append((-row * eta_m, -col * gamma_m, 0.0))
    return tuple(out)


def closest_pair(points) -> tuple[float, int, int]:
    """(distance m, i, j) of the two closest points, 1-based vehicle numbers."""
    best = (math.inf, 0, 0)
    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            d = math.dist(points[i], points[j])
            if d < best[0]:
                best = (d, i + 1, j + 1)
    return best


def touching_pair(points, sizes) -> tuple[float, int, int] | None:
    """(distance m, i, j), 1-based, of the first two points closer than the sum of their
    sizes (m: each vehicle's radius seen from above), or None when no two are."""
    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            d = math.dist(points[i], points[j])
            if d < sizes[i] + sizes[j]:
                return d, i + 1, j + 1
    return None
