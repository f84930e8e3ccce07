"""Leader paths: where the formation's reference is at any time (pure code).

A path is any object with `sample(t) -> PathPoint`: position (m), velocity (m/s) and
acceleration (m/s^2), all ENU, and the heading yaw (rad from east, counter-clockwise) with
its first two derivatives (rad/s, rad/s^2), at time t (s) of the flight. The ones here:

- `Line`: Eq. 31, a straight line at constant speed on a compass heading (the default:
  east at 0.5 m/s, 2 m up, from the leader's start);
- `Waypoints`: straight legs through the points at constant speed; each corner is a turn
  in the horizontal plane whose heading follows a smootherstep (curvature and its rate
  zero where it meets the legs), as short as keeps the centripetal acceleration, and that of the farthest slot
  in the leader's frame, within the airframe's allowance. Velocity and heading rate are
  continuous. The waypoints share one altitude. Without `loop` it starts at the first
  point and stops at the last; a loop is joined where it passes nearest the leader's start;
- `Circle`: constant speed around a centre, starting at the point nearest the leader's start;
- `Figure8`: a lemniscate of Gerono, x = A sin(w t), y = (A/2) sin(2 w t) about a centre,
  A = size/2, w = 2 pi / period.

Headings: `yaw = "path"` faces the direction of travel (a path at rest keeps its last
heading); `yaw = "fixed"` holds one. Every constructor checks its fields and raises
PathError naming the field; `check_turns(accel)` raises if the path needs more horizontal
acceleration than `accel` anywhere, naming the corner or radius and a speed that would work.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol, cast

from bridge import checks
from bridge.frames import Vec3, compass_unit, yaw_enu_from_heading_deg
from controllers.law import ZERO
from controllers.plugins import Registry, keywords, resolve_field

TURN_SHARE = 0.5  # of the acceleration a tilt limit allows (g tan phi_max) a path may use to turn


class PathError(ValueError):
    """A path's field is wrong or the path cannot be flown; the message names the field."""


class PathPoint(NamedTuple):
    """Where a path is at t: position r (m), velocity v (m/s), acceleration a (m/s^2), all
    ENU; heading yaw (rad from east, counter-clockwise), its rate (rad/s) and acceleration (rad/s^2)."""

    r: Vec3
    v: Vec3
    a: Vec3
    yaw: float
    yaw_rate: float = 0.0
    yaw_acc: float = 0.0


class LeaderPath(Protocol):
    """What a path is to the project: its point at any time t (s) of the flight."""

    def sample(self, t: float) -> PathPoint: ...


def turn_allowance(g_m_s2: float, phi_max_rad: float) -> float:
    """The horizontal acceleration (m/s^2) a path may ask for: TURN_SHARE of g tan(phi_max),
    leaving the rest of the tilt to the position loop (and to followers on the outside)."""
    return TURN_SHARE * g_m_s2 * math.tan(phi_max_rad)


def _yaw_of(v: Vec3, a: Vec3, last: float) -> tuple[float, float]:
    """Heading of the horizontal velocity and its rate; at rest, the last heading."""
    h2 = v[0] * v[0] + v[1] * v[1]
    if h2 < 1e-12:
        return last, 0.0
    return math.atan2(v[1], v[0]), (v[0] * a[1] - v[1] * a[0]) / h2


def _number(where: str, value: object, *, positive: bool = False, minimum: float | None = None) -> float:
    return checks.number(where, value, minimum=minimum, positive=positive, error=PathError)


def _point(where: str, value: object) -> Vec3:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise PathError(f"{where} must be [x, y, z] in m (ENU), got {value!r}")
    return tuple(_number(where, c) for c in value)  # type: ignore[return-value]  # three values, as a tuple comprehension builds them


class _Headed:
    """Yaw policy shared by the paths: along the velocity, or fixed."""

    def _init_yaw(self, yaw: str, yaw_deg: float | None, initial_rad: float) -> None:
        if yaw not in ("path", "fixed"):
            raise PathError(f'[leader] yaw must be "path" or "fixed", got {yaw!r}')
        if yaw == "fixed":
            if yaw_deg is None:
                raise PathError('[leader] yaw = "fixed" needs yaw_deg (compass heading, deg clockwise from north)')
            self._fixed: float | None = yaw_enu_from_heading_deg(_number("[leader] yaw_deg", yaw_deg))
        else:
            self._fixed = None
        self._rest_yaw = initial_rad

    def _raw(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        """Position, velocity and acceleration at t (m, m/s, m/s^2, ENU): each path's own."""
        raise NotImplementedError

    def _point_at(self, r: Vec3, v: Vec3, a: Vec3, t: float) -> PathPoint:
        if self._fixed is not None:
            return PathPoint(r, v, a, self._fixed)
        yaw, rate = _yaw_of(v, a, self._rest_yaw)
        if rate == 0.0:
            return PathPoint(r, v, a, yaw)
        h = 1e-4  # s: the yaw rate's derivative, numerically (the paths are smooth between corners)
        _, r1 = _yaw_of(*self._va(t + h), self._rest_yaw)
        _, r0 = _yaw_of(*self._va(t - h), self._rest_yaw)
        return PathPoint(r, v, a, yaw, rate, (r1 - r0) / (2 * h))

    def _va(self, t: float) -> tuple[Vec3, Vec3]:
        p = self._raw(t)
        return p[1], p[2]

    def sample(self, t: float) -> PathPoint:
        r, v, a = self._raw(t)
        return self._point_at(r, v, a, t)


class Line(_Headed):
    """Eq. 31: from `start` (m, ENU; z replaced by altitude) at speed (m/s) on a compass heading."""

    kind = "line"

    def __init__(
        self,
        start: Vec3,
        speed_m_s: float = 0.5,
        heading_deg: float = 90.0,
        altitude_m: float = 2.0,
        yaw: str = "path",
        yaw_deg: float | None = None,
    ):
        self.speed = _number("[leader] speed_m_s", speed_m_s, minimum=0.0)
        self.heading_deg = _number("[leader] heading_deg", heading_deg)
        self.altitude = _number("[leader] altitude_m", altitude_m)
        self.x0, self.y0 = float(start[0]), float(start[1])
        self.dx, self.dy = compass_unit(self.heading_deg)
        self._v = (self.speed * self.dx, self.speed * self.dy, 0.0)
        self._init_yaw(yaw, yaw_deg, math.atan2(self.dy, self.dx))
        self._yaw = self._fixed if self._fixed is not None else math.atan2(self.dy, self.dx)

    def _raw(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        s = self.speed * t
        return (self.x0 + s * self.dx, self.y0 + s * self.dy, self.altitude), self._v, ZERO

    def sample(self, t: float) -> PathPoint:
        s = self.speed * t
        return PathPoint((self.x0 + s * self.dx, self.y0 + s * self.dy, self.altitude), self._v, ZERO, self._yaw)

    def check_turns(self, accel: float) -> None:
        return None  # a straight line needs no turning


class Circle(_Headed):
    """Around `center_m` (its z is the altitude) at `radius_m`, speed (m/s), clockwise or not."""

    kind = "circle"

    def __init__(
        self,
        start: Vec3,
        center_m: list[float],
        radius_m: float,
        speed_m_s: float = 0.5,
        clockwise: bool = False,
        yaw: str = "path",
        yaw_deg: float | None = None,
    ):
        self.center = _point("[leader] center_m", center_m)
        self.radius = _number("[leader] radius_m", radius_m, positive=True)
        self.speed = _number("[leader] speed_m_s", speed_m_s, minimum=0.0)
        if not isinstance(clockwise, bool):
            raise PathError(f"[leader] clockwise must be true or false, got {clockwise!r}")
        self.sign = -1.0 if clockwise else 1.0
        dx, dy = start[0] - self.center[0], start[1] - self.center[1]
        self.theta0 = math.atan2(dy, dx) if math.hypot(dx, dy) > 1e-9 else 0.0
        self.omega = self.sign * self.speed / self.radius
        self._init_yaw(yaw, yaw_deg, self.theta0 + self.sign * math.pi / 2)

    def _raw(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        th = self.theta0 + self.omega * t
        c, s = math.cos(th), math.sin(th)
        R, w = self.radius, self.omega
        return (
            (self.center[0] + R * c, self.center[1] + R * s, self.center[2]),
            (-R * w * s, R * w * c, 0.0),
            (-R * w * w * c, -R * w * w * s, 0.0),
        )

    def check_turns(self, accel: float) -> None:
        need = self.speed**2 / self.radius
        if need > accel:
            raise PathError(
                f"[leader] radius_m {self.radius:g} m at speed_m_s {self.speed:g} m/s needs "
                f"{need:.2f} m/s^2 of turn, more than the airframe's {accel:.2f}: fly at most "
                f"{math.sqrt(accel * self.radius):.2f} m/s, or a radius of at least "
                f"{self.speed**2 / accel:.2f} m"
            )


class Figure8(_Headed):
    """A lemniscate of Gerono about `center_m`: `size_m` long east-west, one lap in `period_s`."""

    kind = "figure8"

    def __init__(
        self,
        start: Vec3,
        center_m: list[float],
        size_m: float,
        period_s: float,
        yaw: str = "path",
        yaw_deg: float | None = None,
    ):
        self.center = _point("[leader] center_m", center_m)
        self.amp = _number("[leader] size_m", size_m, positive=True) / 2.0
        self.period = _number("[leader] period_s", period_s, positive=True)
        self.omega = 2.0 * math.pi / self.period
        self._init_yaw(yaw, yaw_deg, math.pi / 4)  # at t = 0 it heads north-east

    def _raw(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        A, w = self.amp, self.omega
        s1, c1, s2, c2 = math.sin(w * t), math.cos(w * t), math.sin(2 * w * t), math.cos(2 * w * t)
        return (
            (self.center[0] + A * s1, self.center[1] + 0.5 * A * s2, self.center[2]),
            (A * w * c1, A * w * c2, 0.0),
            (-A * w * w * s1, -2.0 * A * w * w * s2, 0.0),
        )

    def check_turns(self, accel: float) -> None:
        need = max(math.hypot(*self._raw(self.period * k / 720.0)[2][:2]) for k in range(720))
        if need > accel:
            fit = self.period * math.sqrt(need / accel)
            raise PathError(
                f"[leader] figure8 of size_m {2 * self.amp:g} m in period_s {self.period:g} s needs "
                f"{need:.2f} m/s^2, more than the airframe's {accel:.2f}: a period_s of at least "
                f"{fit:.1f} s would work"
            )


def smootherstep(u: float) -> tuple[float, float, float]:
    """6u^5 - 15u^4 + 10u^3 and its first two derivatives, u in [0, 1]: from 0 to 1 with
    zero first and second derivatives at both ends."""
    return (
        u * u * u * (10.0 + u * (6.0 * u - 15.0)),
        30.0 * u * u * (1.0 - u) ** 2,
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u),
    )


SMOOTHER_MAX_D1, SMOOTHER_MAX_D2 = 1.875, 5.7735  # the largest |first| and |second| derivative


class _Corner:
    """A horizontal turn by theta (rad, + counter-clockwise) over a length L (m) whose heading
    follows a smootherstep: curvature and its rate 0 at both ends, so the heading's rate and
    acceleration are continuous (followers in the leader's frame do not see their slots
    jump into motion)."""

    STEPS = 1024

    def __init__(self, psi_in: float, theta: float):
        self.psi_in, self.theta = psi_in, theta
        # the unit-length curve (L = 1), integrated once: x(u), y(u)
        xs, ys, x, y = [0.0], [0.0], 0.0, 0.0
        du = 1.0 / self.STEPS
        prev = (math.cos(psi_in), math.sin(psi_in))
        for k in range(1, self.STEPS + 1):
            h = psi_in + theta * smootherstep(k * du)[0]
            cur = (math.cos(h), math.sin(h))
            x += 0.5 * du * (prev[0] + cur[0])
            y += 0.5 * du * (prev[1] + cur[1])
            xs.append(x)
            ys.append(y)
            prev = cur
        self.xs, self.ys = xs, ys
        # by symmetry the curve starts and ends the same distance d from the corner point
        self.d_per_length = math.hypot(x, y) / (2.0 * math.cos(theta / 2.0))

    def length_for(self, v: float, accel: float, reach_m: float) -> float:
        """The shortest L at which the turn's acceleration, and that of a slot reach_m from
        the path, stays within accel (m/s^2) at speed v (m/s)."""
        th = abs(self.theta)
        L = 1e-3
        while L < 1e4:
            kappa = SMOOTHER_MAX_D1 * th / L
            rate, racc = v * kappa, SMOOTHER_MAX_D2 * th * v * v / (L * L)
            if v * v * kappa + reach_m * (rate * rate + racc) <= accel:
                return L
            L *= 1.05
        return L

    def at(self, u: float, L: float) -> tuple[float, float, float, float, float]:
        """(x, y) offset from the turn's start, heading, curvature (1/m), d curvature/ds (1/m^2) at u = s / L."""
        k = min(int(u * self.STEPS), self.STEPS - 1)
        uk = k / self.STEPS
        s0, s1, s2 = smootherstep(u)
        hk, h = self.psi_in + self.theta * smootherstep(uk)[0], self.psi_in + self.theta * s0
        # from the tabulated node, the rest of the way by the trapezoid on the exact headings
        x = (self.xs[k] + 0.5 * (u - uk) * (math.cos(hk) + math.cos(h))) * L
        y = (self.ys[k] + 0.5 * (u - uk) * (math.sin(hk) + math.sin(h))) * L
        return x, y, self.psi_in + self.theta * s0, self.theta * s1 / L, self.theta * s2 / (L * L)


class Waypoints(_Headed):
    """Straight legs through waypoints (m, ENU) at speed (m/s); each corner a smooth turn in
    the horizontal plane (see _Corner) as short as the airframe's allowance lets it be."""

    kind = "waypoints"

    def __init__(
        self,
        start: Vec3,
        waypoints_m: list[list[float]],
        speed_m_s: float = 0.5,
        loop: bool = False,
        yaw: str = "path",
        yaw_deg: float | None = None,
        turn_accel_m_s2: float = 1.0,
        reach_m: float = 0.0,
    ):
        if not isinstance(waypoints_m, (list, tuple)) or len(waypoints_m) < 2:
            raise PathError(f"[leader] waypoints_m needs at least 2 points [x, y, z] (m, ENU), got {waypoints_m!r}")
        pts = [_point(f"[leader] waypoints_m[{i}]", p) for i, p in enumerate(waypoints_m)]
        for i, p in enumerate(pts):
            if p[2] != pts[0][2]:  # corners are turns in the horizontal plane; a climbing leg would jump
                raise PathError(
                    f"[leader] waypoints_m[{i}] is at z = {p[2]:g} m, waypoints_m[0] at {pts[0][2]:g} m: "
                    "the waypoints of a path share one altitude"
                )
        self.speed = _number("[leader] speed_m_s", speed_m_s, minimum=0.0)
        if not isinstance(loop, bool):
            raise PathError(f"[leader] loop must be true or false, got {loop!r}")
        self.loop, self.points = loop, pts
        self.turn_accel, self.reach = turn_accel_m_s2, reach_m
        self._s0 = 0.0
        self._build()
        if loop and self.total > 0:  # a loop is joined where it passes nearest the leader's start
            probe = [k * self.total / 2000 for k in range(2000)]
            self._s0 = min(probe, key=lambda s0: math.dist(self._at_s(s0)[0][:2], tuple(start[:2])))
        d = self.pieces[0][2]
        self._init_yaw(yaw, yaw_deg, math.atan2(d[1], d[0]))

    def _build(self) -> None:
        pts, n = self.points, len(self.points)
        legs = []  # (start, unit direction, length)
        for i in range(n if self.loop else n - 1):
            a, b = pts[i], pts[(i + 1) % n]
            d = tuple(b[k] - a[k] for k in range(3))
            length = math.sqrt(sum(x * x for x in d))
            if length < 1e-9:
                raise PathError(f"[leader] waypoints_m[{(i + 1) % n}] repeats the point before it")
            legs.append((a, tuple(x / length for x in d), length))
        corners = {}  # leg j -> (corner, cut d, L) at the waypoint where leg j starts
        for j in range(0 if self.loop else 1, len(legs)):
            din, dout = legs[j - 1][1], legs[j][1]
            h_in, h_out = math.atan2(din[1], din[0]), math.atan2(dout[1], dout[0])
            theta = (h_out - h_in + math.pi) % (2 * math.pi) - math.pi
            if abs(theta) < 1e-9 or math.hypot(din[0], din[1]) < 1e-9 or math.hypot(dout[0], dout[1]) < 1e-9:
                continue
            if abs(theta) > math.pi - 1e-3:
                raise PathError(f"[leader] waypoints_m[{j % n}] turns straight back: no turn can fly it")
            c = _Corner(h_in, theta)
            L = c.length_for(self.speed, self.turn_accel, self.reach)
            cut = L * c.d_per_length
            room = min(math.hypot(*legs[j - 1][1][:2]) * legs[j - 1][2], math.hypot(*dout[:2]) * legs[j][2]) / 2.0
            if cut > room + 1e-9:
                fit = self.speed
                while fit > 0.01 and c.length_for(fit, self.turn_accel, self.reach) * c.d_per_length > room:
                    fit *= 0.95
                raise PathError(
                    f"[leader] the corner at waypoints_m[{j % n}] needs {cut:.2f} m of each leg at "
                    f"speed_m_s {self.speed:g} m/s but its legs leave {room:.2f} m: fly at most "
                    f"{fit:.2f} m/s, or move the waypoints apart"
                )
            corners[j] = (c, cut, L)
        pieces: list[tuple[Any, ...]] = []  # ("line", start, dir, length) / ("turn", start, corner, L, z)
        for j, (a, d, length) in enumerate(legs):
            cut_in = corners[j][1] / math.hypot(d[0], d[1]) if j in corners else 0.0
            nxt = (j + 1) % len(legs) if self.loop else j + 1
            dn = legs[nxt % len(legs)][1]
            cut_out = corners[nxt][1] / math.hypot(d[0], d[1]) if nxt in corners else 0.0
            pieces.append(("line", tuple(a[k] + d[k] * cut_in for k in range(3)), d, length - cut_in - cut_out))
            if nxt in corners:
                c, cut, L = corners[nxt]
                p = pts[(j + 1) % n]
                pieces.append(
                    (
                        "turn",
                        (p[0] - d[0] / math.hypot(d[0], d[1]) * cut, p[1] - d[1] / math.hypot(d[0], d[1]) * cut, p[2]),
                        c,
                        L,
                        dn,
                    )
                )
        self.pieces = pieces
        self.lengths = [p[3] for p in pieces]
        self.total = sum(self.lengths)

    def _state(self, t: float) -> tuple[Vec3, Vec3, Vec3, float | None, float, float]:
        """(r, v, a, yaw or None, yaw rate, yaw acceleration) at t."""
        return self._at_s(self._s0 + self.speed * t)

    def _at_s(self, s: float) -> tuple[Vec3, Vec3, Vec3, float | None, float, float]:
        if self.loop and self.total > 0:
            s %= self.total
        elif s >= self.total:  # the last point reached: the path stops there
            _, a0, d, length = self.pieces[-1]
            return tuple(a0[k] + d[k] * length for k in range(3)), ZERO, ZERO, None, 0.0, 0.0
        for piece, length in zip(self.pieces, self.lengths, strict=True):
            if s <= length or piece is self.pieces[-1]:
                break
            s -= length
        v = self.speed
        if piece[0] == "line":
            _, a0, d, _ = piece
            return tuple(a0[k] + d[k] * s for k in range(3)), tuple(d[k] * v for k in range(3)), ZERO, None, 0.0, 0.0
        _, a0, c, L, _ = piece
        x, y, psi, kappa, dkappa = c.at(min(1.0, s / L), L)
        ch, sh = math.cos(psi), math.sin(psi)
        r = (a0[0] + x, a0[1] + y, a0[2])
        return r, (v * ch, v * sh, 0.0), (-v * v * kappa * sh, v * v * kappa * ch, 0.0), psi, v * kappa, v * v * dkappa

    def _raw(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        return self._state(t)[:3]

    def sample(self, t: float) -> PathPoint:
        r, v, a, psi, rate, racc = self._state(t)
        if self._fixed is not None:
            return PathPoint(r, v, a, self._fixed)
        if psi is None:  # on a leg (or stopped): its heading, not turning
            yaw, _ = _yaw_of(v, a, self._rest_yaw)
            return PathPoint(r, v, a, yaw)
        return PathPoint(r, v, a, psi, rate, racc)

    def check_turns(self, accel: float) -> None:
        return None  # each corner's length is chosen from the allowance and checked in _build


PATHS = Registry(
    "path",
    "formation_sil.paths",
    {"line": Line, "waypoints": Waypoints, "circle": Circle, "figure8": Figure8},
    PathError,
    "sample(t)",
)
GIVEN = ("turn_accel_m_s2", "reach_m")  # keywords the project fills in, not the table


def from_table(
    table: dict[str, Any], start: Vec3, turn_accel: float, reach_m: float = 0.0, duration_s: float | None = None
) -> LeaderPath:
    """The path of a scenario's [leader] table (`path` = a registered name or module:Class;
    the rest of the keys are that path's), turning within turn_accel (m/s^2) for a slot
    reach_m from the path in the leader's frame. A path that is not the project's own is
    also sampled over duration_s (s) and refused where it is not finite or turns harder
    than that. Raises PathError naming the field."""
    kw = dict(table)
    kind = kw.pop("path", "line")
    cls = resolve_field(PATHS, kind, "[leader] path")
    named, required, var_kw = keywords(cls, skip=1)  # the [leader] keys: its keywords after `start`
    allowed = named - set(GIVEN)
    unknown = sorted(set(kw) - allowed) if not var_kw else []
    if unknown:
        raise PathError(
            f'[leader] unknown key {unknown[0]!r} for path = "{kind}" (accepted: '
            f"{', '.join(sorted(allowed | {'path'}))})"
        )
    missing = sorted(required - set(kw) - set(GIVEN))
    if missing:
        raise PathError(f'[leader] path = "{kind}" needs {", ".join(repr(m) for m in missing)}')
    for key, value in (("turn_accel_m_s2", turn_accel), ("reach_m", reach_m)):
        if key in named:
            kw[key] = value
    try:
        path = cls(start, **kw)
    except PathError:
        raise
    except (TypeError, ValueError) as exc:
        raise PathError(f'[leader] path = "{kind}": {exc}') from None
    except Exception as exc:
        raise PathError(f'[leader] path = "{kind}" failed to build: {type(exc).__name__}: {exc}') from None
    if hasattr(path, "check_turns"):
        path.check_turns(turn_accel)
    if not PATHS.is_builtin(kind):
        check_sampled(path, kind, turn_accel, reach_m, duration_s if duration_s is not None else 60.0)
    made: LeaderPath = path
    return made


SAMPLE_S = 0.05  # s between the samples a plug-in path is checked at


def check_sampled(path: LeaderPath, kind: str, turn_accel: float, reach_m: float, duration_s: float) -> None:
    """Refuse a path whose samples over [0, duration_s] are not PathPoints of finite numbers,
    or that needs more horizontal acceleration (m/s^2) than turn_accel at a slot reach_m (m)
    from it in the leader's frame."""
    n = max(1, int(math.ceil(duration_s / SAMPLE_S)))
    worst, when = 0.0, 0.0
    for k in range(n + 1):
        t = k * SAMPLE_S
        try:
            p = PathPoint(*path.sample(t))
            nums = (*p.r, *p.v, *p.a, p.yaw, p.yaw_rate, p.yaw_acc)
            ok = len(p.r) == len(p.v) == len(p.a) == 3 and all(math.isfinite(float(x)) for x in nums)
        except Exception as exc:
            raise PathError(f'[leader] path = "{kind}": sample({t:g}) failed: {type(exc).__name__}: {exc}') from None
        if not ok:
            raise PathError(
                f'[leader] path = "{kind}": sample({t:g}) is not a PathPoint of finite numbers '
                f"(r, v, a: 3 each, m, m/s, m/s^2 ENU; yaw rad, yaw_rate rad/s, yaw_acc rad/s^2): {p!r}"
            )
        need = math.hypot(p.a[0], p.a[1]) + reach_m * math.hypot(p.yaw_rate * p.yaw_rate, p.yaw_acc)
        if need > worst:
            worst, when = need, t
    if worst > turn_accel * 1.0001:
        raise PathError(
            f'[leader] path = "{kind}" needs {worst:.2f} m/s^2 of horizontal acceleration at '
            f"t = {when:g} s, more than the airframe's {turn_accel:.2f} m/s^2: fly it slower or wider"
        )


def nominal_speed(path: LeaderPath) -> float:
    """A path's speed (m/s): its `nominal_speed` or `speed`; else its mean horizontal speed
    over its first minute."""
    if hasattr(path, "nominal_speed"):
        return float(path.nominal_speed)
    if isinstance(path, Figure8):
        n = 720
        return sum(math.hypot(*path._raw(path.period * k / n)[1][:2]) for k in range(n)) / n
    if hasattr(path, "speed"):
        return float(path.speed)
    n = 1200
    return sum(math.hypot(*path.sample(60.0 * k / n).v[:2]) for k in range(n)) / n


class Shifted:
    """A path started at t0: its own t = 0 falls at the flight's t0."""

    def __init__(self, path: LeaderPath, t0: float):
        self.path, self.t0 = path, t0
        self.nominal_speed = nominal_speed(path)

    def sample(self, t: float) -> PathPoint:
        return self.path.sample(t - self.t0)


class Respeeded:
    """A path flown faster or slower from t0 on: its speed ramps linearly to ratio times the
    path's own over ramp_s, position and velocity continuous (a time warp of the path)."""

    def __init__(self, path: LeaderPath, t0: float, ratio: float, ramp_s: float):
        self.path, self.t0, self.ratio, self.ramp = path, t0, ratio, ramp_s
        self.nominal_speed = nominal_speed(path) * ratio

    def _tau(self, t: float) -> tuple[float, float, float]:
        """Path time, its rate and its second derivative at flight time t."""
        dt = t - self.t0
        if dt <= 0:
            return t, 1.0, 0.0
        r, T = self.ratio, self.ramp
        if T > 0 and dt < T:
            k = (r - 1.0) / T
            return self.t0 + dt + 0.5 * k * dt * dt, 1.0 + k * dt, k
        done = self.t0 + (0.5 * (1.0 + r) * T if T > 0 else 0.0)
        return done + r * (dt - (T if T > 0 else 0.0)), r, 0.0

    def sample(self, t: float) -> PathPoint:
        if t <= self.t0:
            return self.path.sample(t)
        tau, rate, acc = self._tau(t)
        p = self.path.sample(tau)
        v = cast(Vec3, tuple(x * rate for x in p.v))
        a = cast(Vec3, tuple(p.a[k] * rate * rate + p.v[k] * acc for k in range(3)))
        return PathPoint(p.r, v, a, p.yaw, p.yaw_rate * rate, p.yaw_acc * rate * rate + p.yaw_rate * acc)


class Blend:
    """From path `old` to path `new` over [t0, t0 + T]: r = (1 - w) old + w new with w a
    smootherstep of time, so position, velocity and acceleration stay continuous."""

    def __init__(self, old: LeaderPath, new: LeaderPath, t0: float, T: float):
        self.old, self.new, self.t0, self.T = old, new, t0, T
        self.nominal_speed = nominal_speed(new)

    def sample(self, t: float) -> PathPoint:
        if t < self.t0:
            return self.old.sample(t)
        if self.T <= 0 or t >= self.t0 + self.T:
            return self.new.sample(t)
        w, w1, w2 = smootherstep((t - self.t0) / self.T)
        w1, w2 = w1 / self.T, w2 / (self.T * self.T)
        o, n = self.old.sample(t), self.new.sample(t)
        dr = tuple(n.r[k] - o.r[k] for k in range(3))
        dv = tuple(n.v[k] - o.v[k] for k in range(3))
        r = cast(Vec3, tuple(o.r[k] + w * dr[k] for k in range(3)))
        v = cast(Vec3, tuple(o.v[k] + w * dv[k] + w1 * dr[k] for k in range(3)))
        a = cast(Vec3, tuple(o.a[k] + w * (n.a[k] - o.a[k]) + 2 * w1 * dv[k] + w2 * dr[k] for k in range(3)))
        dy = (n.yaw - o.yaw + math.pi) % (2 * math.pi) - math.pi
        return PathPoint(
            r,
            v,
            a,
            o.yaw + w * dy,
            o.yaw_rate + w * (n.yaw_rate - o.yaw_rate) + w1 * dy,
            o.yaw_acc + w * (n.yaw_acc - o.yaw_acc) + 2 * w1 * (n.yaw_rate - o.yaw_rate) + w2 * dy,
        )
