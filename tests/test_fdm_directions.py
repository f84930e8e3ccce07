"""The JSBSim vehicle responds the right way to the controller's torques, and frames agree."""

import math

import pytest

from controllers.cascade import Reference, VehicleController, VehicleState
from nodes.fdm import Multirotor

ORIGIN = dict(origin_lat_deg=-23.2, origin_lon_deg=-45.9)


def _hover_with_torque(tau, seconds=0.3):
    o = Multirotor((0.0, 0.0, 2.0), **ORIGIN)
    weight = o.model.mass_kg * o.model.world.g0_m_s2
    ctrl = VehicleController(o.model)
    o.set_throttles(ctrl.mixer.throttles(weight, tau))
    o.step(int(seconds * 360))
    return o.state()


def test_roll_torque_rolls_right_side_down():
    # +tau1 about X_B (forward) turns Y_B (left) toward Z_B (up): left side up, right down.
    s = _hover_with_torque((0.05, 0.0, 0.0))
    roll, pitch, _ = s.euler_ned
    assert roll > math.radians(1.0) and abs(pitch) < 1e-6


def test_pitch_torque_pitches_nose_down():
    # +tau2 about Y_B (left) turns Z_B toward X_B: the nose goes down.
    s = _hover_with_torque((0.0, 0.05, 0.0))
    roll, pitch, _ = s.euler_ned
    assert pitch < -math.radians(1.0) and abs(roll) < 1e-6


def test_yaw_torque_turns_counter_clockwise_seen_from_above():
    # +tau3 about Z_B (up) is counter-clockwise from above: the compass heading decreases.
    s = _hover_with_torque((0.0, 0.0, 0.02), seconds=1.0)
    assert s.w[2] > 0.0  # FLU yaw rate
    assert math.degrees(s.euler_ned[2]) < 90.0 - 1.0  # started facing east (heading 90 deg)


def _fly_to(target, seconds=8.0):
    o = Multirotor((0.0, 0.0, 2.0), **ORIGIN)
    ctrl = VehicleController(o.model, law="tracking")
    lon0, lat0 = o.state().geodetic[1], o.state().geodetic[0]
    for _ in range(int(seconds * 90)):
        st = o.state()
        out = ctrl.step(VehicleState(st.t, st.r, st.v, st.R, st.w), Reference(target))
        o.set_throttles(out.throttles)
        o.step(4)
    st = o.state()
    return st, st.geodetic[0] - lat0, st.geodetic[1] - lon0


def test_flies_east_and_sees_east():
    st, dlat, dlon = _fly_to((3.0, 0.0, 2.0))
    assert st.r == pytest.approx((3.0, 0.0, 2.0), abs=0.05)
    assert dlon > 0 and abs(dlat) < 1e-9  # JSBSim's own longitude grew: it really went east


def test_flies_north_and_climbs():
    st, dlat, dlon = _fly_to((0.0, 3.0, 3.0))
    assert st.r == pytest.approx((0.0, 3.0, 3.0), abs=0.05)
    assert dlat > 0 and abs(dlon) < 1e-9
    assert st.geodetic[2] == pytest.approx(3.0, abs=0.05)


def test_fdm_rate_below_360_hz_is_refused():
    with pytest.raises(ValueError, match="360"):
        Multirotor((0.0, 0.0, 2.0), fdm_rate_hz=90.0, **ORIGIN)
