"""controllers/_kernels.c, the per-vehicle step's compiled arithmetic, against the Python
paths: the cascade (position law, attitude loop, allocation: the same throttles, thrust,
direction, torque and mixer state) and the rotor watch (the same lag, residual and verdict),
to the bit, on any input; where the compiled path declines, the Python path runs, with its
own answer or error."""

import dataclasses
import math
import os
import struct
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aircraft import model as aircraft_model
from analysis import reference
from bridge import compiled as compiled_mod
from bridge import frames
from controllers import kernels
from controllers.allocation import Mixer
from controllers.cascade import VehicleController
from controllers.law import ZERO, Airframe, Reference, VehicleState
from controllers.position import TrackingLaw
from controllers.rotor_watch import WARM_UP_PERIODS, RotorWatch
from sil import scenario as scenario_mod
from tests.conftest import skip_unless_compiled_expected

compiled = pytest.mark.skipif(
    kernels.cascade is None, reason="controllers/_kernels.c is not built here: the Python paths alone run"
)
MODELS = {name: aircraft_model.load(name) for name in ("gyro200_x8", "iris")}


def test_the_kernels_are_built_where_a_compiler_was():
    # setup.py builds them where it can (optional): with a C compiler here they must be in
    # use, or every test below would skip and say nothing
    skip_unless_compiled_expected()
    assert kernels.cascade is not None and kernels.rotor_residual is not None


def bits(x):
    """A value as comparable bits: floats by their IEEE bytes (-0.0's too), a NaN as NaN.
    A NaN's sign and payload are not kept even by Python: out of two NaNs, CPython's generic
    float arithmetic and the one its interpreter specializes a hot line to may return either,
    so the same line gives one NaN on its first calls and another once warm."""
    if isinstance(x, float):
        return "nan" if math.isnan(x) else struct.pack("<d", x)
    if isinstance(x, tuple):
        return (type(x).__name__, *(bits(v) for v in x))
    return x


def outcome(c: VehicleController, s, ref):
    """(output, mixer.sent, mixer.last) as bits, or the error's type and text."""
    try:
        out = c.step(s, ref)
    except Exception as exc:  # the error is part of what must be the same
        return (type(exc).__name__, str(exc))
    return bits(out), bits(c.mixer.sent), bits(c.mixer.last)


def pair(model: str, law: str = "tracking", without: frozenset[int] = frozenset()):
    """The same controller twice: compiled and (kernel off) Python."""
    a, b = (VehicleController(MODELS[model], law, vehicle=2) for _ in range(2))
    if without:
        a.mixer, b.mixer = Mixer(MODELS[model], without), Mixer(MODELS[model], without)
    b._kernel = None
    return a, b


def same(a: VehicleController, b: VehicleController, s, ref) -> None:
    ran = a.compiled_steps
    assert outcome(a, s, ref) == outcome(b, s, ref)
    assert b.compiled_steps == 0
    return a.compiled_steps > ran


anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
flight = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False, width=64)
small = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False, width=64)
number = st.one_of(flight, anything, st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300]))
vec = st.tuples(number, number, number)
angles = st.tuples(small, st.floats(-1.5, 1.5), small)


@st.composite
def states(draw):
    """A VehicleState: a true rotation (from Euler angles) or any nine numbers."""
    if draw(st.booleans()):
        roll, pitch, heading = draw(angles)
        R = frames.attitude_enu_from_euler_ned(roll, pitch, heading)
    else:
        R = tuple(draw(vec) for _ in range(3))
    return VehicleState(draw(flight), draw(vec), draw(vec), R, draw(vec))


@st.composite
def references(draw):
    a = draw(st.one_of(st.just(ZERO), st.just((0.0, 0.0, 0.0)), st.just((-0.0, 0.0, -0.0)), vec))
    return Reference(draw(vec), draw(st.one_of(st.just(ZERO), vec)), a, draw(st.one_of(small, number)))


@compiled
@settings(max_examples=600, deadline=None)
@given(
    st.sampled_from(sorted(MODELS)),
    st.sampled_from(["tracking", "paper"]),
    states(),
    references(),
)
def test_the_compiled_cascade_gives_the_python_bits_on_any_input(model, law, s, ref):
    a, b = pair(model, law)
    same(a, b, s, ref)


@compiled
@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from(sorted(MODELS)),
    st.tuples(*[flight] * 3),
    st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    angles,
    st.tuples(*[st.floats(-3.0, 3.0)] * 3),
    st.tuples(*[flight] * 3),
    st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    small,
)
def test_in_flight_the_compiled_cascade_takes_every_period(model, r, v, euler, w, r_d, v_d, yaw):
    a, b = pair(model)
    s = VehicleState(1.0, r, v, frames.attitude_enu_from_euler_ned(*euler), w)
    assert same(a, b, s, Reference(r_d, v_d, ZERO, yaw))
    assert same(a, b, s, Reference(r_d, v_d, (0.1, -0.2, 0.3), yaw))


@compiled
def test_the_compiled_cascade_declines_what_python_would_refuse_or_does_otherwise():
    a, b = pair("gyro200_x8")
    level = frames.attitude_enu_from_euler_ned(0.0, 0.0, 0.0)
    s = VehicleState(0.0, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), level, (0.0, 0.0, 0.0))
    declined = [
        (s, Reference((0.0, 0.0, 2.0), yaw=math.inf)),  # math.cos(inf) raises ValueError
        (s, Reference((0, 0, 2))),  # ints: Python's arithmetic, not C's
        (s._replace(r=[0.0, 0.0, 2.0]), Reference((0.0, 0.0, 2.0))),  # a list
        (s._replace(v=(math.nan, 0.0, 0.0)), Reference((0.0, 0.0, 2.0))),  # not finite: a LawFailure
    ]
    for state, ref in declined:
        assert not same(a, b, state, ref)
    assert "which is not finite" in outcome(a, *declined[-1])[1]
    assert same(a, b, s, Reference((0.0, 0.0, 2.0)))


@compiled
def test_gains_limits_and_a_new_mixer_reach_the_compiled_cascade():
    """What a ground station's PARAM_SET replaces (the law's gains and limits), a motor
    failure's new mixer, and new attitude gains: the compiled cascade reads them all."""
    a, b = pair("gyro200_x8")
    tilted = frames.attitude_enu_from_euler_ned(0.2, -0.1, 0.3)
    s = VehicleState(0.0, (0.5, -0.4, 1.5), (0.3, 0.1, -0.2), tilted, (0.1, -0.2, 0.05))
    ref = Reference((3.0, 2.0, 2.5), (0.5, 0.0, 0.0), ZERO, 0.4)
    before = outcome(a, s, ref)
    for c in (a, b):
        c.law.gains = dataclasses.replace(c.law.gains, k3=c.law.gains.k3 * 2.0)
        c.law.limits = dataclasses.replace(c.law.limits, phi_max_rad=math.radians(10.0))
    assert same(a, b, s, ref) and outcome(a, s, ref) != before
    for c in (a, b):
        c.mixer = Mixer(c.model, without=frozenset({3}))
    assert same(a, b, s, ref) and a.mixer.last[2] == 0.0
    for c in (a, b):
        c.attitude.gains = dataclasses.replace(c.attitude.gains, kw=(0.0, 0.0, 0.0))
    assert same(a, b, s, ref) and a.attitude.flat[3:6] == (0.0, 0.0, 0.0)


class OwnUpdate(TrackingLaw):
    def update(self, inp):
        return super().update(inp)._replace(f=10.0)


class OwnThrust(TrackingLaw):
    def thrust(self, state, ref, dt):
        f, v = super().thrust(state, ref, dt)
        return 10.0, v


@pytest.mark.parametrize("law", ["integral", OwnUpdate, OwnThrust])
def test_laws_the_compiled_cascade_does_not_compute_fly_their_python(law):
    model = MODELS["gyro200_x8"]
    c = VehicleController(model, law if isinstance(law, str) else law({}, Airframe.from_model(model)))
    assert c._kernel is None
    s = VehicleState(0.0, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), frames.attitude_enu_from_euler_ned(0.0, 0.0, 0.0), ZERO)
    out = c.step(s, Reference((1.0, 0.0, 2.0)))
    assert c.compiled_steps == 0
    if not isinstance(law, str):
        assert out.f == 10.0


# --- the rotor watch -------------------------------------------------------------------------


def watched(w: RotorWatch):
    """What a watch keeps from one period to the next, as bits."""
    return bits(w._prev), bits(w._lag), w._streak, w._warm, sorted(w.failed)


wrench = st.tuples(number, number, number, number)


@st.composite
def periods(draw):
    """A run of (state, sent wrench, throttles) a period apart, now and then a period lost,
    repeated or late, at any height."""
    t, out = draw(st.floats(0.0, 100.0)), []
    for _ in range(draw(st.integers(2, WARM_UP_PERIODS + 6))):
        t += draw(st.sampled_from([1 / 90, 1 / 90, 1 / 90, 1 / 90, 0.0, 2 / 90, 0.9 / 90]))
        s = draw(states())
        out.append((s._replace(t=t), draw(wrench), draw(st.tuples(*[st.floats(0.0, 1.0)] * 8))))
    return out


@compiled
@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(MODELS)), periods())
def test_the_compiled_rotor_watch_keeps_the_python_lag_and_verdicts_on_any_input(model, run):
    a, b = (RotorWatch(MODELS[model], 90.0) for _ in range(2))
    b.compiled = None
    mixer = Mixer(MODELS[model])
    n = len(MODELS[model].rotors)
    for s, sent, last in run:
        mixer.sent, mixer.last = sent, last[:n]
        got = []
        for w in (a, b):
            try:
                got.append(w.check(s, mixer))
            except Exception as exc:  # the error is part of what must be the same
                got.append((type(exc).__name__, str(exc)))
        assert got[0] == got[1] and watched(a) == watched(b)


def test_the_rotor_watch_reads_only_floats_of_its_own():
    w = RotorWatch(MODELS["gyro200_x8"], 90.0)
    assert len(w.flat) == 16 and all(type(x) is float for x in w.flat)  # else the compiled path declines


@compiled
def test_the_compiled_rotor_watch_declines_what_is_not_floats_in_tuples():
    w = RotorWatch(MODELS["gyro200_x8"], 90.0)
    level = frames.attitude_enu_from_euler_ned(0.0, 0.0, 0.0)
    s = VehicleState(1.0, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), level, (0.0, 0.0, 0.0))
    lag = ((20.0, 0.0, 0.0, 0.0), (20.0, 0.0, 0.0, 0.0))
    ok = kernels.rotor_residual(s._replace(t=1.0 - 1 / 90), s, lag, lag[0], True, w.flat)
    assert ok is not None and ok[1] is None  # a vehicle in hover: nothing to match
    for prev, now in (
        (s._replace(t=1), s),  # an int time
        (s, s._replace(v=[0.0, 0.0, 0.0])),  # a list
        (s, s._replace(R=[list(row) for row in level])),
    ):
        assert kernels.rotor_residual(prev, now, lag, lag[0], True, w.flat) is None


@compiled
@pytest.mark.parametrize("rotor", [1, 6])
def test_a_motor_failure_is_found_in_the_same_period_with_the_same_flight_both_ways(rotor, monkeypatch):
    sc = scenario_mod.with_overrides(scenario_mod.load(), duration_s=5.0, motor_failures=[(2, rotor, 4.0)])
    flights = []
    for on in (True, False):
        if not on:
            monkeypatch.setattr(kernels, "cascade", None)
            monkeypatch.setattr(kernels, "rotor_residual", None)
        rows: list = []
        m = reference.fly(sc, rows=rows)
        flights.append((rows, m["vehicle_events"]))
    assert flights[0] == flights[1]
    assert [e["rotor"] for e in flights[0][1] if e["event"] == "motor_failure_detected"] == [rotor]


def test_the_variable_rules_the_compiled_kernels_out():
    code = "from controllers import kernels; print(kernels.cascade, kernels.rotor_residual)"
    env = dict(os.environ, **{compiled_mod.VARIABLE: "1"})
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.split() == ["None", "None"], out.stdout + out.stderr
