"""The per-vehicle step: what one vehicle decides in one control period, as pure code.

From the time, the vehicle's own state and what it has heard from the vehicles it listens
to, it decides the reference (the leader: the path of Eq. 31; a follower: the vehicle it
follows plus its slot, Eq. 30; held while that vehicle is lost) and runs the cascade (law,
attitude, allocation) to throttles. The controller node, the analytical reference model
and the benchmark's floor all call it, so the SIL and the model differ only in the physics.
"""

from __future__ import annotations

from typing import NamedTuple

from aircraft import model as aircraft_model
from controllers import formation
from controllers.cascade import Output, VehicleController
from controllers.law import Heard, Reference, VehicleState
from controllers.leader_link import LeaderTracker

LEADER = 1


class StepResult(NamedTuple):
    output: Output  # throttles, thrust, thrust direction, torque
    ref: Reference  # the reference the law was given (ref.r is logged as the command r_d)
    event: str | None  # "leader_lost" / "leader_regained" when that changed this period


class VehicleStep:
    """One vehicle of a scenario: `hear()` what arrives, `update()` once per period."""

    def __init__(self, vehicle: int, sc, model: aircraft_model.VehicleModel | None = None):
        if vehicle < 1:
            raise ValueError(f"vehicle numbers start at 1, got {vehicle}")
        self.i = vehicle
        self.formation = sc.formation_model
        self.model = model or aircraft_model.load(sc.airframe(vehicle))
        self.cascade = VehicleController(self.model, sc.law, sc.control_rate_hz, sc.law_params_dict, vehicle)
        self.carry_forward = getattr(self.cascade.law, "carry_forward", True)
        self.follows = sc.followed(vehicle)  # the topology's: the vehicle its reference is built on
        self.tracker = LeaderTracker(sc.leader_timeout_s) if self.follows is not None else None
        self._others: dict[int, Heard] = {}  # the newest sample of every other vehicle it hears (a mesh)
        self._hold: tuple | None = None  # the last formation position, held while the leader is lost (m, ENU)

    @property
    def events(self) -> list[dict]:
        return self.tracker.events if self.tracker else []

    def hear(self, sample: Heard) -> bool:
        """A sample of a vehicle this one hears; False, and ignored, when it is not newer
        than the newest one of that vehicle."""
        if sample.vehicle == self.follows:
            return self.tracker.offer(sample)
        old = self._others.get(sample.vehicle)
        if old is not None and sample.t_s <= old.t_s:
            return False
        self._others[sample.vehicle] = sample
        return True

    def reference(self, t: float, s: VehicleState) -> tuple[Reference, str | None]:
        """The reference for time t: the path for the leader; for a follower, the newest
        sample of the vehicle it follows plus the offset between their slots (Eq. 30), or its
        last reference position held while that vehicle is lost."""
        if self.tracker is None:
            return self.formation.reference(LEADER, t), None
        tracker = self.tracker
        event = tracker.update(t)
        leader = tracker.latest
        if tracker.lost or leader is None:
            if self._hold is None:
                self._hold = s.r  # no formation reference yet: hold where we are
            return Reference(self._hold), event
        r_l = formation.extrapolate(leader.r, leader.v, tracker.age(t)) if self.carry_forward else leader.r
        ref = self.formation.reference(self.i, t, self.follows, r_l, leader.v)
        self._hold = ref.r
        return ref, event

    def update(self, t: float, s: VehicleState) -> StepResult:
        """The throttles for period t (s); raises cascade.LawFailure if the law fails."""
        ref, event = self.reference(t, s)
        heard = (self.tracker.latest,) if self.tracker is not None and self.tracker.latest is not None else ()
        if self._others:
            heard = tuple(sorted(heard + tuple(self._others.values()), key=lambda h: h.vehicle))
        return StepResult(self.cascade.step(s, ref, heard), ref, event)
