"""What a vehicle has been told to do: its mode, and the reference each mode gives. Pure code.

Modes (the HEARTBEAT mapping is nodes/gcs_modes.py's):
- formation: the scenario's own. The leader flies its path, a follower its slot. Coming
  back from another mode, the reference blends into the formation's along a smootherstep
  over at least `rejoin_s`, longer when the slot is far (peak speed about `cruise_m_s`).
- hold: comes to rest where it is (a Move to its stopping point) and stays there.
- goto: flies to a point (a Move at `cruise_m_s`) and stays there.
- mission: flies the mission's items in order, each a Move that ends at rest. An item is
  reached once its Move has ended and the vehicle is within the item's acceptance radius.
  The vehicle waits the item's hold time there. After the last item it holds.
- offboard: follows the newest setpoint (a position, a velocity, or both). With no
  setpoint for `offboard_timeout_s` it holds, and says so.
- land: comes to rest above where it is and descends at `land_speed_m_s`. Once on the ground
  (below `landed_below_m`, slower than 0.2 m/s, for 1 s) it disarms: zero throttle.

Commands (the records below) come from a ground station (nodes/gcs_commands.py) or
from a scenario's [[events]], both through VehicleStep.command(). `apply(t, command)`
returns what it did in a few words, or raises CommandRefused with the reason: a ground
station answers DENIED and sends the reason as a STATUSTEXT. Positions are ENU metres in
the scenario's frame (origin on the ground), times are the flight's seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

from bridge.frames import Vec3
from controllers.law import ZERO, Reference
from controllers.moves import Move, Still, stopping_point
from controllers.paths import smootherstep

MODES = ("formation", "hold", "goto", "mission", "offboard", "land")
CRITICAL, WARNING, INFO = 2, 4, 6  # a notice's severity: syslog's numbers, which MAVLink's MAV_SEVERITY uses
MAX_SPEED_M_S = 15.0  # the fastest cruise speed a command may ask for
LANDED_SPEED_M_S = 0.2
LANDED_FOR_S = 1.0


class CommandRefused(ValueError):
    """A command that is not carried out; str() is the reason, for the ground station."""


def check_speed(v: float) -> None:
    """A commanded speed (m/s): CommandRefused unless finite and in (0, MAX_SPEED_M_S]."""
    if not (math.isfinite(v) and 0.0 < v <= MAX_SPEED_M_S):
        raise CommandRefused(f"speed must be in (0, {MAX_SPEED_M_S:g}] m/s, got {v}")


@dataclass(frozen=True)
class Settings:
    """How commanded flight flies ([guidance] in a scenario)."""

    cruise_m_s: float = 2.0  # goto and mission speed until a change of speed
    accel_m_s2: float = 1.0  # the most a move accelerates
    max_goto_m: float = 500.0  # no goto or mission item farther than this from home
    land_speed_m_s: float = 0.7
    offboard_timeout_s: float = 0.5
    rejoin_s: float = 4.0  # the shortest blend back into the formation
    landed_below_m: float = 0.3


# --- commands ----------------------------------------------------------------------------
@dataclass(frozen=True)
class SetMode:
    mode: str  # one of MODES


@dataclass(frozen=True)
class Goto:
    r: Vec3  # target, m ENU
    speed_m_s: float | None = None  # None: the cruise speed
    yaw: float | None = None  # rad, ENU (from east, counter-clockwise); None: keep


@dataclass(frozen=True)
class SetSpeed:
    """A new cruise speed (m/s); None: back to the default (MAVLink's -2), which is
    `cruise_m_s` for goto and missions and the scenario's path speed in formation."""

    speed_m_s: float | None


@dataclass(frozen=True)
class Land:
    pass


@dataclass(frozen=True)
class MissionItem:
    r: Vec3  # m ENU
    hold_s: float = 0.0
    accept_m: float = 0.5  # acceptance radius
    yaw: float | None = None  # rad ENU; None: keep
    speed_m_s: float | None = None  # a change of cruise speed from this item on (DO_CHANGE_SPEED)


@dataclass(frozen=True)
class SetMission:
    items: tuple[MissionItem, ...]


@dataclass(frozen=True)
class StartMission:
    first: int = 0


@dataclass(frozen=True)
class Setpoint:
    r: Vec3 | None = None  # m ENU
    v: Vec3 | None = None  # m/s ENU
    yaw: float | None = None  # rad ENU


@dataclass(frozen=True)
class Arm:
    armed: bool


@dataclass
class Notice:
    """Something a ground station should hear of: kind "mode", "reached", "current", "text"."""

    kind: str
    value: object
    severity: int = INFO


class Guidance:
    """One vehicle's mode and commanded reference. `reference()` once per period."""

    def __init__(self, vehicle: int, settings: Settings, home: Vec3):
        self.i, self.cfg, self.home = vehicle, settings, tuple(home)
        self.mode = "formation"
        self.armed = True
        self.cruise = settings.cruise_m_s
        self.mission: tuple[MissionItem, ...] = ()
        self.current = 0  # the mission item flown to (or next)
        self.last: Reference | None = None  # the reference of the period before
        self._traj: Move | Still | None = None  # the trajectory of the commanded modes
        self._rejoin: list[Any] | None = None  # [t0, T or None, old trajectory]
        self.mission_phase = "idle"  # "moving" / "holding" / "done"
        self._hold_until = 0.0
        self._setpoint: Setpoint | None = None
        self._setpoint_t = -math.inf
        self._offboard_r: Vec3 | None = None
        self._t = self._prev_t = 0.0
        self._landed_since: float | None = None
        self.notices: list[Notice] = []
        self.events: list[dict[str, Any]] = []

    # --- commands --------------------------------------------------------------------------
    def apply(self, t: float, cmd: object) -> str:
        """Carry out a command at time t (s); what was done, or CommandRefused."""
        if isinstance(cmd, Setpoint):
            return self._setpoint_in(t, cmd)
        if isinstance(cmd, Arm):
            return self._arm(t, cmd.armed)
        if isinstance(cmd, SetMission):
            return self._set_mission(cmd.items)
        if not self.armed and not (isinstance(cmd, SetMode) and cmd.mode in ("hold", "land")):
            raise CommandRefused(f"V{self.i} is disarmed on the ground: arm it first")
        if isinstance(cmd, SetMode):
            return self._set_mode(t, cmd.mode)
        if isinstance(cmd, Goto):
            self._check_target("goto", cmd.r)
            if cmd.speed_m_s is not None:
                check_speed(cmd.speed_m_s)
                self.cruise = cmd.speed_m_s
            self._traj = self._move(t, cmd.r, cmd.yaw)
            self._enter(t, "goto")
            return f"goto {math.dist(self._from(t).r, cmd.r):.1f} m at {self.cruise:g} m/s"
        if isinstance(cmd, SetSpeed):
            speed = self.cfg.cruise_m_s if cmd.speed_m_s is None else cmd.speed_m_s
            check_speed(speed)
            self.cruise = speed
            if self.mode in ("goto", "mission") and self._traj is not None and t < self._traj.end_s:
                self._traj = self._move(t, self._traj.p1, self._traj.yaw)  # the same target, re-timed
            return f"cruise speed {self.cruise:g} m/s"
        if isinstance(cmd, Land):
            return self._set_mode(t, "land")
        if isinstance(cmd, StartMission):
            if not self.mission:
                raise CommandRefused(f"V{self.i} has no mission: upload one first")
            if not 0 <= cmd.first < len(self.mission):
                raise CommandRefused(f"V{self.i}'s mission has items 0..{len(self.mission) - 1}, not {cmd.first}")
            self.current = cmd.first
            return self._set_mode(t, "mission", restart=True)
        raise CommandRefused(f"V{self.i} does not know the command {type(cmd).__name__}")

    def _set_mode(self, t: float, mode: str, restart: bool = False) -> str:
        if mode not in MODES:
            raise CommandRefused(f"no mode {mode!r}: the modes are {', '.join(MODES)}")
        if mode == self.mode and not restart:
            return f"already in {mode}"
        if mode == "formation":
            self._rejoin = [t, None, self._traj or Still(self._from(t).r, self._from(t).yaw)]
        elif mode in ("hold", "goto"):  # goto without a target: stop where it is
            ref = self._from(t)
            self._traj = (
                Move(
                    t,
                    ref.r,
                    ref.v,
                    ref.a,
                    stopping_point(ref.r, ref.v, self.cfg.accel_m_s2),
                    self.cruise,
                    self.cfg.accel_m_s2,
                    ref.yaw,
                )
                if self.armed
                else Still(ref.r, ref.yaw)
            )
        elif mode == "mission":
            if not self.mission:
                raise CommandRefused(f"V{self.i} has no mission: upload one first")
            self._next_item(t)
        elif mode == "offboard":
            if self._setpoint is None or t - self._setpoint_t > self.cfg.offboard_timeout_s:
                raise CommandRefused(
                    f"V{self.i} has had no offboard setpoint for {self.cfg.offboard_timeout_s:g} s: "
                    "stream setpoints first"
                )
            self._offboard_r = self._from(t).r
        elif mode == "land":
            ref = self._from(t)
            x, y, _ = stopping_point(ref.r, ref.v, self.cfg.accel_m_s2)
            self._traj = Move(
                t, ref.r, ref.v, ref.a, (x, y, -0.5), self.cfg.land_speed_m_s, self.cfg.accel_m_s2, ref.yaw
            )
            self._landed_since = None
        self._enter(t, mode)
        return f"mode {mode}"

    def _enter(self, t: float, mode: str) -> None:
        if mode != "formation":
            self._rejoin = None
        if mode != self.mode:
            self.mode = mode
            self.notices.append(Notice("mode", mode))
            self.events.append({"t_s": round(t, 6), "event": "mode", "mode": mode})

    def _arm(self, t: float, armed: bool) -> str:
        if armed == self.armed:
            return "armed" if armed else "disarmed"
        if not armed:
            if self.last is not None and self.last.r[2] > self.cfg.landed_below_m:
                raise CommandRefused(f"V{self.i} is in the air: land it first")
            self.armed = False
        else:
            self.armed = True
            ref = self._from(t)
            self._traj = Still(ref.r, ref.yaw)
            self._enter(t, "hold")
        self.events.append({"t_s": round(t, 6), "event": "armed" if armed else "disarmed"})
        return "armed" if armed else "disarmed"

    def _set_mission(self, items: tuple[MissionItem, ...]) -> str:
        if self.mode == "mission":
            raise CommandRefused(f"V{self.i} is flying its mission: switch to hold before replacing it")
        for n, item in enumerate(items):
            self._check_target(f"mission item {n}", item.r)
            if item.speed_m_s is not None:
                check_speed(item.speed_m_s)
            if not (
                math.isfinite(item.hold_s) and item.hold_s >= 0 and math.isfinite(item.accept_m) and item.accept_m > 0
            ):
                raise CommandRefused(f"mission item {n}: hold time and acceptance radius must be finite, >= 0 and > 0")
        self.mission, self.current, self.mission_phase = tuple(items), 0, "idle"
        return f"mission of {len(items)} items"

    def _setpoint_in(self, t: float, sp: Setpoint) -> str:
        for name, vec in (("position", sp.r), ("velocity", sp.v)):
            if vec is not None and not all(math.isfinite(x) for x in vec):
                raise CommandRefused(f"offboard {name} setpoint is not finite")
        if sp.r is None and sp.v is None:
            raise CommandRefused("offboard setpoint has neither a position nor a velocity")
        if sp.r is not None:
            self._check_target("offboard setpoint", sp.r)
        if sp.v is not None and math.sqrt(sum(x * x for x in sp.v)) > MAX_SPEED_M_S:
            raise CommandRefused(f"offboard velocity setpoint is faster than {MAX_SPEED_M_S:g} m/s")
        self._setpoint, self._setpoint_t = sp, t
        return "setpoint"

    def _check_target(self, what: str, r: Vec3) -> None:
        if len(r) != 3 or not all(math.isfinite(x) for x in r):
            raise CommandRefused(f"{what}: the position is not finite")
        d = math.dist(r, self.home)
        if d > self.cfg.max_goto_m:
            raise CommandRefused(f"{what} is {d:.0f} m from home, farther than max_goto_m = {self.cfg.max_goto_m:g} m")
        if r[2] < 0.0:
            raise CommandRefused(f"{what} is {-r[2]:.1f} m below the ground")

    # --- the reference ---------------------------------------------------------------------
    def _from(self, t: float) -> Reference:
        """The reference a new trajectory starts from: the last one given."""
        return self.last if self.last is not None else Reference(cast(Vec3, self.home), ZERO, ZERO, 0.0)

    def _move(self, t: float, target: Vec3, yaw: float | None) -> Move:
        ref = self._from(t)
        return Move(t, ref.r, ref.v, ref.a, target, self.cruise, self.cfg.accel_m_s2, ref.yaw if yaw is None else yaw)

    def _next_item(self, t: float) -> None:
        item = self.mission[self.current]
        if item.speed_m_s is not None:
            self.cruise = item.speed_m_s
        self._traj = self._move(t, item.r, item.yaw)
        self.mission_phase = "moving"
        self.notices.append(Notice("current", self.current))

    def reference(self, t: float, r: Vec3, v: Vec3, formation_ref: Reference | None) -> Reference:
        """The reference for period t given the vehicle's position r and velocity v (ENU) and
        the formation's reference (None when there is none, e.g. the leader is lost)."""
        self._prev_t, self._t = self._t, t
        if self.mode == "formation" and self._rejoin is None:
            ref = formation_ref if formation_ref is not None else self._from(t)  # none yet: where it was told last
            self.last = ref
            return ref
        if self.mode == "formation":
            ref = self._rejoining(t, formation_ref)
        else:
            if self.mode == "mission":
                self._mission_step(t, r)
            elif self.mode == "offboard":
                off = self._offboard(t)
                if off is not None:
                    self.last = off
                    return off
            elif self.mode == "land":
                self._landing(t, r, v)
            ref = self._trajectory().sample(t)
        self.last = ref
        return ref

    def _trajectory(self) -> Move | Still:
        """The commanded modes' trajectory (there is one in every mode but formation)."""
        if self._traj is None:
            raise RuntimeError(f"V{self.i} in mode {self.mode} has no trajectory")
        return self._traj

    def _rejoining(self, t: float, new: Reference | None) -> Reference:
        rejoin = self._rejoin
        assert rejoin is not None  # only called while rejoining
        t0, T, old_traj = rejoin
        old: Reference = old_traj.sample(t)
        if new is None:
            return old
        if T is None:  # the blend's length, now that the formation's reference is known
            T = max(self.cfg.rejoin_s, 15.0 * math.dist(old.r, new.r) / (8.0 * self.cruise))
            rejoin[1] = T
        if t >= t0 + T:
            self._rejoin = None
            return new
        w, w1, w2 = smootherstep((t - t0) / T)
        w1, w2 = w1 / T, w2 / (T * T)
        dr = [new.r[k] - old.r[k] for k in range(3)]
        dv = [new.v[k] - old.v[k] for k in range(3)]
        rr = tuple(old.r[k] + w * dr[k] for k in range(3))
        vv = tuple(old.v[k] + w * dv[k] + w1 * dr[k] for k in range(3))
        aa = tuple(old.a[k] + w * (new.a[k] - old.a[k]) + 2 * w1 * dv[k] + w2 * dr[k] for k in range(3))
        dy = (new.yaw - old.yaw + math.pi) % (2 * math.pi) - math.pi
        return Reference(cast(Vec3, rr), cast(Vec3, vv), cast(Vec3, aa), old.yaw + w * dy)

    def _mission_step(self, t: float, r: Vec3) -> None:
        item = self.mission[self.current]
        if self.mission_phase == "moving" and t >= self._trajectory().end_s and math.dist(r, item.r) <= item.accept_m:
            self.notices.append(Notice("reached", self.current))
            self.events.append({"t_s": round(t, 6), "event": "mission_item_reached", "seq": self.current})
            self.mission_phase, self._hold_until = "holding", t + item.hold_s
        if self.mission_phase == "holding" and t >= self._hold_until:
            if self.current + 1 < len(self.mission):
                self.current += 1
                self._next_item(t)
            else:
                self.mission_phase = "done"
                self.notices.append(Notice("text", f"V{self.i} mission done: holding"))
                self._traj = Still(item.r, self._trajectory().yaw)
                self._enter(t, "hold")

    def _offboard(self, t: float) -> Reference | None:
        """The offboard reference, or None (and hold) once the setpoints have stopped."""
        sp = self._setpoint
        last = self._from(t)
        if sp is None:  # offboard is entered only with a setpoint (_setpoint_in)
            raise RuntimeError(f"V{self.i} is in offboard mode without a setpoint")
        if t - self._setpoint_t > self.cfg.offboard_timeout_s:
            self.notices.append(
                Notice(
                    "text", f"V{self.i} offboard setpoints stopped {t - self._setpoint_t:.2f} s ago: holding", WARNING
                )
            )
            self.events.append({"t_s": round(t, 6), "event": "offboard_timeout"})
            self._set_mode(t, "hold")
            return None
        yaw = last.yaw if sp.yaw is None else sp.yaw
        if sp.r is not None:
            return Reference(sp.r, sp.v if sp.v is not None else ZERO, ZERO, yaw)
        dt = max(0.0, t - self._prev_t)
        v = sp.v if sp.v is not None else ZERO
        start = self._offboard_r if self._offboard_r is not None else last.r
        self._offboard_r = cast(Vec3, tuple(start[k] + v[k] * dt for k in range(3)))
        return Reference(self._offboard_r, v, ZERO, yaw)

    def _landing(self, t: float, r: Vec3, v: Vec3) -> None:
        if not self.armed:
            return
        slow = math.sqrt(sum(x * x for x in v)) < LANDED_SPEED_M_S
        if r[2] < self.cfg.landed_below_m and slow:
            if self._landed_since is None:
                self._landed_since = t
            elif t - self._landed_since >= LANDED_FOR_S:
                self.armed = False
                self.notices.append(Notice("text", f"V{self.i} landed: disarmed"))
                self.events.append({"t_s": round(t, 6), "event": "landed"})
        else:
            self._landed_since = None
