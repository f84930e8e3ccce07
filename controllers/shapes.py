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
from typing import Any, Protocol, Sequence, cast

from bridge.frames import Vec3
from controllers.plugins import Registry, keywords, resolve_field


class Shape(Protocol):
    """What a shape is to the project: the slots of n vehicles, (forward, left, up) in m, vehicle 1's first."""

    def slots(self, n: int) -> Sequence[Sequence[float]]: ...


class ShapeError(ValueError):
    """A shape cannot place the fleet; the message names the field."""


class _Spaced:
    """The project's shapes: eta_m (longitudinal spacing, m) and gamma_m (lateral, m)."""

    def __init__(self, eta_m: float = 2.6, gamma_m: float = 1.5):
        self.eta_m, self.gamma_m = float(eta_m), float(gamma_m)

    def slots(self, n: int) -> tuple[Vec3, ...]:
        return ((0.0, 0.0, 0.0),) + tuple(self.slot(i, n) for i in range(2, n + 1))

    def slot(self, i: int, n: int) -> Vec3:
        raise NotImplementedError


class V(_Spaced):
    """The paper's triangle, row by row: vehicles 2k and 2k+1 at (-k eta, -k gamma), (-k eta, +k gamma)."""

    def slot(self, i: int, n: int) -> Vec3:
        row = i // 2
        side = -1.0 if i % 2 == 0 else 1.0
        return (-row * self.eta_m, side * row * self.gamma_m, 0.0)


class Line(_Spaced):
    """Abreast, alternately right and left: (0, -k gamma), (0, +k gamma)."""

    def slot(self, i: int, n: int) -> Vec3:
        k = i // 2
        return (0.0, (-1.0 if i % 2 == 0 else 1.0) * k * self.gamma_m, 0.0)


class Column(_Spaced):
    """One behind the other, (-(i - 1) eta, 0)."""

    def slot(self, i: int, n: int) -> Vec3:
        return (-(i - 1) * self.eta_m, 0.0, 0.0)


class Diamond(_Spaced):
    """(-eta, +gamma), (-eta, -gamma), (-2 eta, 0), then the same again behind."""

    def slot(self, i: int, n: int) -> Vec3:
        block, j = divmod(i - 2, 3)
        x0 = -2.0 * block * self.eta_m
        e, g = self.eta_m, self.gamma_m
        return ((x0 - e, g, 0.0), (x0 - e, -g, 0.0), (x0 - 2 * e, 0.0, 0.0))[j]


class Ring(_Spaced):
    """The followers evenly on an ellipse of semi-axes eta (forward) and gamma (lateral), the first straight behind."""

    def slot(self, i: int, n: int) -> Vec3:
        ang = math.pi + 2.0 * math.pi * (i - 2) / (n - 1)
        return (self.eta_m * math.cos(ang), self.gamma_m * math.sin(ang), 0.0)


class Grid(_Spaced):
    """ceil(sqrt(N)) columns gamma apart, rows eta apart, the leader front left."""

    def slot(self, i: int, n: int) -> Vec3:
        cols = math.ceil(math.sqrt(n))
        row, col = divmod(i - 1, cols)
        return (-row * self.eta_m, -col * self.gamma_m, 0.0)


class Custom:
    """`slots_m = [[forward, left, up], ...]`, one for each of vehicles 2..N (m)."""

    def __init__(self, slots_m: Sequence[Sequence[float]] = ()):
        self.slots_m = tuple(tuple(float(c) for c in s) for s in slots_m)

    def slots(self, n: int) -> tuple[Vec3, ...]:
        if len(self.slots_m) < n - 1:
            raise ShapeError(f"[formation] slots_m has {len(self.slots_m)} slots for {n - 1} followers")
        return ((0.0, 0.0, 0.0),) + cast(tuple[Vec3, ...], self.slots_m[: n - 1])


SHAPE_REGISTRY = Registry(
    "shape",
    "formation_sil.shapes",
    {"v": V, "line": Line, "column": Column, "diamond": Diamond, "ring": Ring, "grid": Grid, "custom": Custom},
    ShapeError,
    "slots(n)",
)
SHAPES = tuple(SHAPE_REGISTRY.builtin)  # the project's own
COMMON = ("eta_m", "gamma_m", "slots_m")  # [formation] keys every shape may be given; passed if it takes them


def resolve(name: str) -> type:
    """The class of a shape's name or module:Class; ShapeError says what is wrong."""
    return resolve_field(SHAPE_REGISTRY, name, "shape")


def own_keys(name: str) -> set[str]:
    """The keys a shape takes beyond COMMON (a plug-in's own; none for the project's)."""
    named, _, var_kw = keywords(resolve(name))
    return named - set(COMMON)


def build(name: str, common: dict[str, Any], params: dict[str, Any] | None = None) -> Shape:
    """A shape instance: its own keys (params) plus those of `common` (eta_m, gamma_m,
    slots_m) its constructor takes."""
    cls = resolve(name)
    named, required, var_kw = keywords(cls)
    kw = {k: v for k, v in common.items() if k in named or var_kw}
    kw.update(params or {})
    missing = sorted(required - set(kw))
    if missing:
        raise ShapeError(f'[formation] shape = "{name}" needs {", ".join(repr(m) for m in missing)}')
    try:
        return cast(Shape, cls(**kw))
    except ShapeError:
        raise
    except (TypeError, ValueError) as exc:
        raise ShapeError(f'[formation] shape = "{name}": {exc}') from None


def slots_of(shape: Shape, n: int, name: str = "shape") -> tuple[Vec3, ...]:
    """shape.slots(n), checked: n slots of three finite numbers (m), vehicle 1's (0, 0, 0)."""
    try:
        got = tuple(tuple(float(c) for c in s) for s in shape.slots(n))
    except ShapeError:
        raise
    except Exception as exc:
        raise ShapeError(f'[formation] shape = "{name}": slots({n}) failed: {type(exc).__name__}: {exc}') from None
    if len(got) != n or any(len(s) != 3 or not all(math.isfinite(c) for c in s) for s in got):
        raise ShapeError(
            f'[formation] shape = "{name}": slots({n}) must give {n} slots of [forward, left, up] '
            f"in m, finite numbers; got {got!r}"
        )
    if got[0] != (0.0, 0.0, 0.0):
        raise ShapeError(
            f'[formation] shape = "{name}": vehicle 1\'s slot must be (0, 0, 0), the leader flies '
            f"the path; got {got[0]!r}"
        )
    return got  # type: ignore[return-value]  # three values, as a tuple comprehension builds them


def slots(
    shape: str,
    vehicles: int,
    eta_m: float,
    gamma_m: float,
    custom: Sequence[Sequence[float]] = (),
    params: dict[str, Any] | None = None,
) -> tuple[Vec3, ...]:
    """The slot of every vehicle 1..N (index 0 is the leader's, (0, 0, 0))."""
    try:
        made = build(shape, {"eta_m": eta_m, "gamma_m": gamma_m, "slots_m": custom}, params)
    except ShapeError as exc:
        msg = str(exc)
        raise ShapeError(msg if msg.startswith("[formation]") else f"[formation] {msg}") from None
    return slots_of(made, vehicles, shape)


def closest_pair(points: Sequence[Vec3]) -> tuple[float, int, int]:
    """(distance m, i, j) of the two closest points, 1-based vehicle numbers."""
    best = (math.inf, 0, 0)
    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            d = math.dist(points[i], points[j])
            if d < best[0]:
                best = (d, i + 1, j + 1)
    return best


def touching_pair(points: Sequence[Vec3], sizes: Sequence[float]) -> tuple[float, int, int] | None:
    """(distance m, i, j), 1-based, of the first two points closer than the sum of their
    sizes (m: each vehicle's radius seen from above), or None when no two are."""
    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            d = math.dist(points[i], points[j])
            if d < sizes[i] + sizes[j]:
                return d, i + 1, j + 1
    return None
