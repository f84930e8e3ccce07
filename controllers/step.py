"""The per-vehicle step: what one vehicle decides in one control period, as pure code.

From the time, the vehicle's own state and what it has heard from the vehicles it listens
to, it decides the reference (the leader: the path of Eq. 31; a follower: the vehicle it
follows plus its slot, Eq. 30; held while that vehicle is lost) and runs the cascade (law,
attitude, allocation) to throttles. The controller node, the analytical reference model
and the benchmark's floor all call it, so the SIL and the model differ only in the physics.

With sensors on (the scenario's [sensors] profile is not "truth"), `know()` runs the
vehicle's estimator (controllers/estimators.py) on that period's readings and everything
after it (the reference, the law, the attitude loop, the failsafes) reads the estimate;
the true state reaches only the crash watch, the world's judge of a crash. With `truth`
no estimator runs and the step reads the true state, as the paper's scheme does.

What the vehicle is told beyond its slot (hold, goto, mission, offboard, land; a change of
speed; a parameter) reaches it through one entry point, `command()`, from a ground station
or from the scenario's [[events]] at their times (controllers/guidance.py has the modes).
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol

from aircraft import model as aircraft_model
from bridge.frames import Vec3
from controllers import formation, guidance, paths
from controllers.allocation import AllocationError, Mixer
from controllers.cascade import Output, VehicleController
from controllers.crash import CrashWatch
from controllers.estimate import Estimate, EstimatorSetup
from controllers.law import ZERO, Heard, Reference, VehicleState
from controllers.leader_link import LeaderTracker
from controllers.params import ParamRefused, VehicleParams
from controllers.rotor_watch import RotorWatch
from controllers.sensors import Readings, SensorSpec

LEADER = 1


class StepResult(NamedTuple):
    output: Output  # throttles, thrust, thrust direction, torque
    ref: Reference  # the reference the law was given (ref.r is logged as the command r_d)
    event: str | None  # "leader_lost" / "leader_regained" when that changed this period


class StepScenario(Protocol):
    """What the per-vehicle step reads of a scenario, and nothing more
    (controllers.scenario.Scenario is one; an in-process study may pass its own)."""

    @property
    def formation_model(self) -> formation.Formation: ...  # the leader's path and every slot
    @property
    def formation(self) -> formation.FormationSpec: ...  # the shape the slots come from
    @property
    def control_rate_hz(self) -> float: ...  # Hz
    @property
    def fdm_rate_hz(self) -> float: ...  # Hz, of the plant (the rotor watch's motor-lag model)
    @property
    def law(self) -> str: ...  # a registered name or module:Class
    @property
    def law_params_dict(self) -> dict[str, Any]: ...  # the law's own [law] keys
    @property
    def guidance(self) -> guidance.Settings: ...  # the commanded modes' settings ([guidance])
    @property
    def leader_timeout_s(self) -> float: ...  # s: the vehicle it follows is lost after this silence

    def airframe(self, vehicle: int) -> str: ...  # that vehicle's airframe name

    def initial_position(self, vehicle: int) -> Vec3: ...  # m ENU: where it starts (its home)

    def commands_for(self, vehicle: int) -> list[tuple[float, object]]: ...  # (at_s, command) in time order

    def followed(self, vehicle: int) -> int | None: ...  # whose position its reference is built on

    def sensors_for(self, vehicle: int) -> SensorSpec: ...  # what it carries (profile "truth": none)

    @property
    def estimator(self) -> str: ...  # "truth", a registered name or module:Class
    @property
    def estimator_params_dict(self) -> dict[str, Any]: ...  # the estimator's own [estimator] keys


class SetParam(NamedTuple):
    name: str
    value: float


class VehicleStep:
    """One vehicle of a scenario: `hear()` what arrives, `update()` once per period."""

    def __init__(
        self,
        vehicle: int,
        sc: StepScenario,
        model: aircraft_model.VehicleModel | None = None,
        motor_tau_s: float | None = None,
    ):
        """`motor_tau_s`: the plant's motor lag for the rotor watch (the model's; 0 for a plant without)."""
        if vehicle < 1:
            raise ValueError(f"vehicle numbers start at 1, got {vehicle}")
        self.i = vehicle
        self.formation = sc.formation_model  # shared until this vehicle changes its own (copied then)
        self._scenario_path = sc.formation_model.path  # its speed is the default a change of speed returns to
        self.spec = sc.formation
        self.rate = sc.control_rate_hz
        self.law_name = sc.law
        self.model = model or aircraft_model.load(sc.airframe(vehicle))
        self.cascade = VehicleController(self.model, sc.law, sc.control_rate_hz, sc.law_params_dict, vehicle)
        self.guidance = guidance.Guidance(vehicle, sc.guidance, sc.initial_position(vehicle))
        self.params = VehicleParams(self)
        self._scheduled = list(sc.commands_for(vehicle))  # (at_s, command) from [[events]], in time order
        self._recorded: list[dict[str, Any]] = []  # commands and parameters, for metrics.json events
        self._idle = Output((0.0,) * len(self.model.rotors), 0.0, (0.0, 0.0, 1.0), ZERO)
        self.crash = CrashWatch(vehicle)  # the ground of the simulated world is flat at z = 0
        self.rotor_watch = RotorWatch(self.model, sc.control_rate_hz, sc.fdm_rate_hz, motor_tau_s)
        self.carry_forward = getattr(self.cascade.law, "carry_forward", True)
        self.follows = sc.followed(vehicle)  # the topology's: the vehicle its reference is built on
        self.tracker = LeaderTracker(sc.leader_timeout_s) if self.follows is not None else None
        self._others: dict[int, Heard] = {}  # the newest sample of every other vehicle it hears (a mesh)
        self._hold: tuple[Any, ...] | None = None  # the last formation position, held while the leader is lost (m, ENU)
        self.sensors = sc.sensors_for(vehicle)
        self.estimator = None
        if self.sensors.active:
            from controllers import estimators

            setup = EstimatorSetup(vehicle, sc.control_rate_hz, self.model.world.g0_m_s2, self.sensors)
            self.estimator = estimators.build(sc.estimator, sc.estimator_params_dict, setup)
        self.estimate: Estimate | None = None  # the newest estimate (None without sensors)
        self._known: VehicleState | None = None  # what the vehicle knows of itself this period

    @property
    def events(self) -> list[dict[str, Any]]:
        """Leader lost and regained, modes, mission items reached, parameters, in time order."""
        own = (self.tracker.events if self.tracker else []) + self.guidance.events + self._recorded
        return sorted(own, key=lambda e: e["t_s"])

    def record(self, event: dict[str, Any]) -> None:
        self._recorded.append(event)

    def command(self, t: float, cmd: object, by: str = "gcs") -> str:
        """Carry out a command (a controllers.guidance record or a SetParam) at time t (s):
        what was done, or guidance.CommandRefused / params.ParamRefused with the reason."""
        if isinstance(cmd, SetParam):
            value = self.params.set(t, cmd.name, cmd.value)
            return f"{cmd.name} = {value:g}"
        if isinstance(cmd, guidance.SetSpeed) and self.guidance.mode == "formation":
            speed = paths.nominal_speed(self._scenario_path) if cmd.speed_m_s is None else cmd.speed_m_s
            return self._respeed(t, speed)
        done = self.guidance.apply(t, cmd)
        if not isinstance(cmd, guidance.Setpoint):
            self.record(
                {"t_s": round(t, 6), "event": "command", "command": type(cmd).__name__, "by": by, "result": done}
            )
        return done

    def _respeed(self, t: float, speed: float) -> str:
        """The leader's path flown at a new speed from t (over RESHAPE_S)."""
        if self.follows is not None:
            raise guidance.CommandRefused(
                f"V{self.i} flies its slot at vehicle {self.follows}'s speed: "
                "command the leader, or take this vehicle out of the formation"
            )
        guidance.check_speed(speed)
        now = paths.nominal_speed(self.formation.path)
        if now <= 0:
            raise guidance.CommandRefused(f"V{self.i}'s path is not moving: it has no speed to change")
        f = self.formation.copy()
        f.path = paths.Respeeded(f.path, t, speed / now, 2.0)
        self.formation = f
        self.record({"t_s": round(t, 6), "event": "command", "command": "SetSpeed", "result": f"path at {speed:g} m/s"})
        return f"path speed {speed:g} m/s"

    def reshape(self, t: float, transition_s: float, spec: formation.FormationSpec) -> None:
        """This vehicle's formation takes spec's slots from t over transition_s (its own copy)."""
        f = self.formation.copy()
        f.reshape(t, transition_s, spec)
        self.formation, self.spec = f, spec

    def hear(self, sample: Heard) -> bool:
        """A sample of a vehicle this one hears; False, and ignored, when it is not newer
        than the newest one of that vehicle."""
        if sample.vehicle == self.follows and self.tracker is not None:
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
        tracker, tracker_of = self.tracker, self.follows if self.follows is not None else LEADER
        event = tracker.update(t)
        leader = tracker.latest
        if tracker.lost or leader is None:
            if self._hold is None:
                self._hold = s.r  # no formation reference yet: hold where we are
            return Reference(self._hold), event
        r_l, v_l = leader.r, leader.v
        if self.carry_forward:  # formation.extrapolate, written out: this runs every period
            age = t - leader.t_s
            r_l = (r_l[0] + v_l[0] * age, r_l[1] + v_l[1] * age, r_l[2] + v_l[2] * age)
        ref = self.formation.reference(self.i, t, tracker_of, r_l, v_l)
        self._hold = ref.r
        return ref, event

    def know(self, t: float, truth: VehicleState, readings: Readings | None = None) -> VehicleState:
        """What the vehicle knows of its own state at period t (s): the estimator's estimate
        from this period's readings, or the true state without sensors. Called once a
        period, before update() (which calls it itself when it was not)."""
        if self.estimator is None:
            self._known = truth
            return truth
        if readings is None:
            raise ValueError(f"V{self.i} carries sensors ({self.sensors.profile}) but got no readings at t = {t:.3f} s")
        self.estimate = self.estimator.update(readings)
        self._known = self.estimate.state
        return self._known

    def update(self, t: float, truth: VehicleState, readings: Readings | None = None) -> StepResult:
        """The throttles for period t (s) from the vehicle's true state (the crash watch's)
        and, with sensors, that period's readings; raises cascade.LawFailure if the law fails."""
        if self.estimator is None:
            known = truth
        else:
            known = self._known if self._known is not None and self._known.t == t else self.know(t, truth, readings)
            self._known = None
        if self._scheduled and t >= self._scheduled[0][0] - 1e-9:
            self._run_scheduled(t)
        if self.crash.crash is None and self.crash.check(t, truth.r[2], truth.v, truth.R):
            self._crashed(t)
        s = known
        ref, event = self.reference(t, s)
        ref = self.guidance.reference(t, s.r, s.v, ref)
        if not self.guidance.armed:
            self.rotor_watch.reset()
            return StepResult(self._idle, ref, event)
        failed = self.rotor_watch.check(s, self.cascade.mixer)
        if failed is not None:
            self._rotor_failed(t, failed)
        cascade = self.cascade
        if not cascade.reads_context:  # a StateLaw: no heard, no slots to build
            return StepResult(cascade.step(s, ref), ref, event)
        heard: tuple[Heard, ...] = (
            (self.tracker.latest,) if self.tracker is not None and self.tracker.latest is not None else ()
        )
        if self._others:
            heard = tuple(sorted(heard + tuple(self._others.values()), key=lambda h: h.vehicle))
        return StepResult(cascade.step(s, ref, heard, formation.Slots(self.formation, t)), ref, event)

    def _run_scheduled(self, t: float) -> None:
        """The scenario's commands that fall due by t; a refused one is recorded with its reason."""
        while self._scheduled and t >= self._scheduled[0][0] - 1e-9:
            _, cmd = self._scheduled.pop(0)
            try:
                self.command(t, cmd, by="scenario")
            except (guidance.CommandRefused, ParamRefused) as exc:
                self.record(
                    {
                        "t_s": round(t, 6),
                        "event": "command_refused",
                        "command": type(cmd).__name__,
                        "by": "scenario",
                        "reason": str(exc),
                    }
                )

    def _rotor_failed(self, t: float, rotor: int) -> None:
        """Allocate over the rotors left (the pseudo-inverse without the failed columns), if they can fly."""
        out = sorted(self.rotor_watch.failed)
        event = {"t_s": round(t, 6), "event": "motor_failure_detected", "rotor": rotor}
        try:
            self.cascade.mixer = Mixer(self.model, without=frozenset(out))
        except AllocationError as exc:
            event["reallocated"] = False
            text = f"V{self.i} motor {rotor} FAILED at {t:.2f} s; cannot fly on: {exc}"
        else:
            event["reallocated"] = True
            left = len(self.model.rotors) - len(out)
            text = f"V{self.i} motor {rotor} failed at {t:.2f} s: flying on {left} rotors"
        self.record(event)
        self.guidance.notices.append(guidance.Notice("text", text, guidance.CRITICAL))

    def _crashed(self, t: float) -> None:
        crash = self.crash.crash
        if crash is None:
            return
        why = crash["why"]
        self.record(dict(crash))
        self.guidance.notices.append(
            guidance.Notice("text", f"V{self.i} CRASHED at {t:.2f} s: {why}", guidance.CRITICAL)
        )
