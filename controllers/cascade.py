"""One vehicle's control cascade below the formation: position law, attitude loop, allocation.

Pure code: `VehicleController.step(state, ref)` returns the airframe's rotor throttles for a
reference. No sockets, no files. The per-vehicle step (controllers/step.py) decides the
reference and calls it; identification (analysis/sysid.py) drives its pieces directly.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, NamedTuple

from aircraft.model import VehicleModel
from bridge.frames import Mat3, Vec3, tilt_deg_from_up_z
from controllers import kernels, registry
from controllers.allocation import Mixer
from controllers.attitude import AttitudeController
from controllers.gains import attitude_gains
from controllers.law import (
    EMPTY_SLOTS,
    Acceleration,
    Airframe,
    LawInput,
    PositionLaw,
    Reference,
    StateLaw,
    ThrustCommand,
    VehicleState,
    thrust_for,
)
from controllers.position import _Eq24to28

__all__ = ["VehicleController", "VehicleState", "Reference", "Output", "LawFailure", "tilt_deg"]


class Output(NamedTuple):
    throttles: tuple[float, ...]  # one per rotor, in [0, 1]
    f: float  # commanded total thrust, N
    v_des: Vec3  # commanded thrust direction, ENU
    tau: Vec3  # commanded torque, N m, FLU


class LawFailure(RuntimeError):
    """A position law raised, or returned something that is not a finite thrust command."""


_tuple_new = tuple.__new__


class VehicleController:
    """A position law (an instance, or a registry name with its parameters) over the
    attitude loop and the allocation of one airframe."""

    def __init__(
        self,
        model: VehicleModel,
        law: PositionLaw | str = registry.DEFAULT_LAW,
        control_rate_hz: float = 90.0,
        law_params: Mapping[str, Any] | None = None,
        vehicle: int = 1,
    ):
        if not control_rate_hz > 0:
            raise ValueError(f"control rate must be positive, got {control_rate_hz} Hz")
        self.model = model
        self.vehicle = vehicle
        self.dt = 1.0 / control_rate_hz
        self.airframe = Airframe.from_model(model)
        self.law_name = law if isinstance(law, str) else type(law).__name__
        self.law = registry.build(law, law_params, self.airframe) if isinstance(law, str) else law
        self.attitude = AttitudeController(attitude_gains(model.spec, model.inertia_kgm2), model.inertia_kgm2)
        self.mixer = Mixer(model)
        # A StateLaw's thrust(), called without the period's LawInput; None: update(inp).
        self._thrust = StateLaw.direct(self.law)
        self.reads_context = self._thrust is None  # False: step() need not be given heard and slots
        # The paper's and the tracking law (no integral term) over this attitude loop and
        # mixer: the whole cascade in compiled code, the same bits (controllers/_kernels.c)
        self._eq = self.law if isinstance(self.law, _Eq24to28) and self.law.compiled_form else None
        self._kernel = kernels.cascade if self._eq is not None else None
        self.compiled_steps = 0  # the periods the compiled cascade flew

    @property
    def gains(self) -> Any:
        """The law's gains, for the laws that have them (the paper's three do)."""
        return getattr(self.law, "gains", None)

    def step(
        self, s: VehicleState, ref: Reference, heard: tuple[Any, ...] = (), slots: Mapping[int, Reference] = EMPTY_SLOTS
    ) -> Output:
        """Throttles for the reference; a law that raises or returns anything but a finite
        thrust command is a LawFailure naming the law, the vehicle and the time. slots: the
        formation's Reference for each vehicle (LawInput.slots)."""
        kernel, eq = self._kernel, self._eq
        if kernel is not None and eq is not None:
            attitude, mixer = self.attitude, self.mixer
            if type(attitude) is AttitudeController and type(mixer) is Mixer:
                got = kernel(s, ref, eq._flat, eq.mass, eq.g, eq.feed_forward, attitude.flat, mixer.packed)
                if got is not None:
                    throttles, f, v, tau, mixer.sent = got
                    mixer.last = throttles
                    self.compiled_steps += 1
                    out: Output = _tuple_new(Output, (throttles, f, v, tau))
                    return out
        thrust = self._thrust
        if thrust is not None:
            try:
                f, v = thrust(s, ref, self.dt)
            except Exception as exc:
                raise self._failure(s.t, f"raised {type(exc).__name__}: {exc}") from exc
            if not math.isfinite(f + v[0] + v[1] + v[2]):
                raise self._failure(s.t, f"returned {ThrustCommand(f, v)!r}, which is not finite")
        else:
            f, v = self._command(s, ref, heard, slots)
        tau = self.attitude.torque(s.R, s.w, v, ref.yaw)
        return Output(self.mixer.throttles(f, tau), f, v, tau)

    def _command(
        self, s: VehicleState, ref: Reference, heard: tuple[Any, ...], slots: Mapping[int, Reference]
    ) -> tuple[float, Vec3]:
        """(f, v) from any law's update(LawInput), checked to be a finite thrust command."""
        try:
            out = self.law.update(LawInput(s.t, self.dt, s, ref, heard, self.vehicle, slots))
        except Exception as exc:
            raise self._failure(s.t, f"raised {type(exc).__name__}: {exc}") from exc
        try:
            if type(out) is not ThrustCommand:
                if not isinstance(out, (ThrustCommand, Acceleration)):
                    raise self._failure(s.t, f"returned {out!r}, not a ThrustCommand or an Acceleration")
                if isinstance(out, Acceleration):
                    out = thrust_for(out.a, s.R[2][2], self.airframe)
            f, v = out
            if len(v) != 3:
                raise ValueError(f"its thrust direction has {len(v)} components, not 3")
            finite = math.isfinite(f + v[0] + v[1] + v[2])
        except (TypeError, ValueError, IndexError) as exc:
            raise self._failure(s.t, f"returned {out!r}, which is not of the interface's form ({exc})") from None
        if not finite:
            raise self._failure(s.t, f"returned {out!r}, which is not finite")
        return f, v

    def _failure(self, t: float, what: str) -> LawFailure:
        return LawFailure(f"law {self.law_name!r} on vehicle {self.vehicle} {what} at t = {t:.3f} s")


def tilt_deg(R: Mat3) -> float:
    """Inclination of the body Z axis from the vertical (the paper's phi, Eq. 20), deg."""
    return tilt_deg_from_up_z(R[2][2])
