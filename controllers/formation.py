"""The formation: the leader's path and every vehicle's slot on it (Eqs. 29-32), pure code.

The leader tracks its path (controllers/paths.py; Eq. 31's line by default). Each follower
tracks the vehicle it follows plus the offset between their slots (Eq. 30 for the star,
where that vehicle is the leader). Slots (controllers/shapes.py) are in the leader's frame
(they turn with the path's heading psi) or in the world frame (fixed, read as east, north,
up). In the leader's frame a slot s sits at R(psi) s from the leader, and moves with
    d/dt R(psi) s = psi' J R(psi) s,   d2/dt2 = psi'' J R(psi) s - psi'^2 R(psi) s
(J: a quarter turn counter-clockwise), which the followers are given as the reference's
velocity and acceleration. The heading is the path's, known to every vehicle from the
scenario, so no heading has to travel on the links.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping, cast

from bridge.frames import Vec3
from controllers import shapes
from controllers.law import ZERO, Reference
from controllers.paths import LeaderPath, PathPoint, smootherstep


@dataclass(frozen=True)
class FormationSpec:
    shape: str = "v"
    eta_m: float = 2.6  # longitudinal spacing
    gamma_m: float = 1.5  # lateral spacing
    frame: str = "world"  # "leader": slots turn with the leader's heading; "world": they do not
    slots_m: tuple[Vec3, ...] = field(default=())  # shape = "custom": vehicles 2..N
    params: tuple[tuple[str, object], ...] = ()  # a plug-in shape's own keys and values

    def slots(self, vehicles: int) -> tuple[Vec3, ...]:
        """Every vehicle's slot, 1..N (controllers/shapes.py); ShapeError if the shape cannot place them."""
        return shapes.slots(self.shape, vehicles, self.eta_m, self.gamma_m, self.slots_m, dict(self.params))

    def table(self) -> dict[str, Any]:
        """The [formation] table this spec was read from, defaults written out."""
        d = {"shape": self.shape, "eta_m": self.eta_m, "gamma_m": self.gamma_m, "frame": self.frame}
        if self.slots_m:
            d["slots_m"] = [list(p) for p in self.slots_m]
        d.update((k, _lists(v)) for k, v in self.params)
        return d


def _lists(v: Any) -> Any:
    return [_lists(x) for x in v] if isinstance(v, (tuple, list)) else v


def extrapolate(r: Vec3, v: Vec3, age_s: float) -> Vec3:
    """A sample `age_s` old, carried forward to now with its velocity (m, ENU).

    LOCAL_POSITION_NED carries the velocity and the time of its sample, so a follower need
    not lag a moving vehicle by v * (link delay). Exact for a straight line.
    """
    return (r[0] + v[0] * age_s, r[1] + v[1] * age_s, r[2] + v[2] * age_s)


class Formation:
    """A path, a shape and a frame for a fleet of `vehicles`; `reshape()` adds a timed change
    of shape (each slot moves to its new place over a transition, along a smootherstep)."""

    def __init__(self, path: LeaderPath, spec: FormationSpec, vehicles: int):
        self.path, self.spec, self.vehicles = path, spec, vehicles
        self.slots = spec.slots(vehicles)
        self.leader_frame = spec.frame == "leader"
        self._reshapes: list[tuple[float, float, tuple[Vec3, ...]]] = []  # (from t, over s, the new slots)
        # The newest (path, t, point, the leader's Reference): the vehicles of one process that
        # share this formation sample its path once a period (a path is a function of t).
        self._at: tuple[Any, float, PathPoint, Reference] | None = None

    def copy(self) -> "Formation":
        """A copy that can be changed (a new path, a reshape) without changing this one."""
        f = copy.copy(self)
        f._reshapes = list(self._reshapes)
        return f

    def reshape(self, t0: float, transition_s: float, spec: FormationSpec) -> tuple[Vec3, ...]:
        """From t0 the slots move to spec's over transition_s; returns the new slots."""
        new = spec.slots(self.vehicles)
        self._reshapes.append((t0, transition_s, new))
        return new

    def leader(self, t: float) -> PathPoint:
        """The leader's reference at t (Eq. 31 for the default line)."""
        return self._sample(t)[2]

    def _sample(self, t: float) -> tuple[Any, float, PathPoint, Reference]:
        at = self._at
        if at is None or at[1] != t or at[0] is not self.path:
            p = self.path.sample(t)
            at = self._at = (self.path, t, p, Reference(p.r, p.v, p.a, p.yaw))
        return at

    def slot(self, i: int, t: float) -> tuple[Vec3, Vec3, Vec3]:
        """Vehicle i's slot (forward, left, up; m) at t, with its rates (m/s, m/s^2)."""
        s, ds, dds = self.slots[i - 1], ZERO, ZERO
        for t0, T, new in self._reshapes:
            if t < t0:
                break
            n = new[i - 1]
            if T <= 0 or t >= t0 + T:
                s, ds, dds = n, ZERO, ZERO
                continue
            w, w1, w2 = smootherstep((t - t0) / T)
            d = (n[0] - s[0], n[1] - s[1], n[2] - s[2])
            s = (s[0] + w * d[0], s[1] + w * d[1], s[2] + w * d[2])
            ds = cast(Vec3, tuple(w1 / T * x for x in d))
            dds = cast(Vec3, tuple(w2 / (T * T) * x for x in d))
        return s, ds, dds

    def offset(self, i: int, p: PathPoint, t: float) -> tuple[Vec3, Vec3, Vec3]:
        """Vehicle i's slot offset from the leader (m, ENU) and its rates, at path point p
        of time t."""
        s, ds, dds = self.slot(i, t) if self._reshapes else (self.slots[i - 1], ZERO, ZERO)
        if not self.leader_frame:
            return s, ds, dds
        c, sn = math.cos(p.yaw), math.sin(p.yaw)
        x, y = c * s[0] - sn * s[1], sn * s[0] + c * s[1]  # R(psi) s
        dx, dy = c * ds[0] - sn * ds[1], sn * ds[0] + c * ds[1]  # R(psi) s'
        ddx, ddy = c * dds[0] - sn * dds[1], sn * dds[0] + c * dds[1]  # R(psi) s''
        w, dw = p.yaw_rate, p.yaw_acc
        return (
            (x, y, s[2]),
            (-w * y + dx, w * x + dy, ds[2]),
            (-dw * y - w * w * x - 2 * w * dy + ddx, dw * x - w * w * y + 2 * w * dx + ddy, dds[2]),
        )

    def desired(self, i: int, t: float, p: PathPoint | None = None) -> Vec3:
        """Where vehicle i should be at t: r_rd(t) + rho_d^i (the term of Eq. 32), m ENU.
        p: the leader's point at t (leader(t)), when the caller has it already."""
        if p is None:
            p = self.leader(t)
        o = self.offset(i, p, t)[0] if self.leader_frame or self._reshapes else self.slots[i - 1]
        return (p.r[0] + o[0], p.r[1] + o[1], p.r[2] + o[2])

    def reference(
        self, i: int, t: float, followed: int = 1, r_f: Vec3 | None = None, v_f: Vec3 | None = None
    ) -> Reference:
        """Vehicle i's reference at t: the leader's path; a follower's is the position
        (and velocity) of the vehicle it follows plus the offset between their slots."""
        _, _, p, lead = self._sample(t)
        if i == 1:
            return lead
        if r_f is None or v_f is None:
            raise ValueError(f"follower {i} needs the position and velocity of vehicle {followed}")
        if not self.leader_frame and not self._reshapes:  # fixed slots: Eq. 30 as the paper writes it
            s, sf = self.slots[i - 1], self.slots[followed - 1]
            d = s if followed == 1 else (s[0] - sf[0], s[1] - sf[1], s[2] - sf[2])
            return Reference((r_f[0] + d[0], r_f[1] + d[1], r_f[2] + d[2]), v_f, p.a, p.yaw)
        o, do, ddo = self.offset(i, p, t)
        of, dof, ddof = self.offset(followed, p, t)
        r = tuple(r_f[k] + o[k] - of[k] for k in range(3))
        v = tuple(v_f[k] + do[k] - dof[k] for k in range(3))
        # The followed vehicle's acceleration is not heard: its reference's stands in.
        a_f = p.a if followed == 1 else tuple(p.a[k] + ddof[k] for k in range(3))
        a = tuple(a_f[k] + ddo[k] - ddof[k] for k in range(3))
        return Reference(r, v, a, p.yaw)  # type: ignore[arg-type]  # three values, as a tuple comprehension builds them


class Slots(Mapping[int, Reference]):
    """Every vehicle's Reference at t (vehicle number -> Reference): its slot on the
    formation's reference, the leader's path point plus the slot's offset (m, m/s, m/s^2
    ENU; the path's heading). Computed when asked, so a law that never looks costs nothing."""

    __slots__ = ("_formation", "_t", "_p", "_cache")

    def __init__(self, formation: Formation, t: float):
        self._formation, self._t = formation, t
        self._p: PathPoint | None = None
        self._cache: dict[int, Reference] = {}

    def __getitem__(self, vehicle: int) -> Reference:
        got = self._cache.get(vehicle)
        if got is not None:
            return got
        if not isinstance(vehicle, int) or not 1 <= vehicle <= self._formation.vehicles:
            raise KeyError(vehicle)
        if self._p is None:
            self._p = self._formation.leader(self._t)
        p = self._p
        o, do, ddo = self._formation.offset(vehicle, p, self._t)
        got = Reference(
            (p.r[0] + o[0], p.r[1] + o[1], p.r[2] + o[2]),
            (p.v[0] + do[0], p.v[1] + do[1], p.v[2] + do[2]),
            (p.a[0] + ddo[0], p.a[1] + ddo[1], p.a[2] + ddo[2]),
            p.yaw,
        )
        self._cache[vehicle] = got
        return got

    def __iter__(self) -> Iterator[int]:
        return iter(range(1, self._formation.vehicles + 1))

    def __len__(self) -> int:
        return self._formation.vehicles
