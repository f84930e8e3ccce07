"""The XML is the single source of truth; the Python view must agree with what JSBSim loads."""

import math

import numpy as np
import pytest

from aircraft import model as aircraft_model
from bridge import units
from nodes.fdm import Multirotor

TABLE1 = {"kf": 28.0269, "ktau": 0.3869, "I1": 0.0628, "I2": 0.0762, "I3": 0.1014}


@pytest.fixture(scope="module")
def vehicle():
    return aircraft_model.load()


@pytest.fixture(scope="module")
def fdm():
    return Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9)


def test_python_view_is_table1(vehicle):
    assert vehicle.mass_kg == 2.132
    assert vehicle.kf_n == TABLE1["kf"] and vehicle.ktau_nm == TABLE1["ktau"]
    assert vehicle.inertia_kgm2 == pytest.approx((TABLE1["I1"], TABLE1["I2"], TABLE1["I3"]), rel=1e-8)
    assert len(vehicle.rotors) == 8
    assert vehicle.world.g0_m_s2 == pytest.approx(9.796, abs=1e-9)


def test_jsbsim_loads_what_python_reads(vehicle, fdm):
    p = fdm.property
    assert p("inertia/mass-slugs") * units.KG_PER_SLUG == pytest.approx(vehicle.mass_kg, rel=1e-6)
    for axis, value in zip(("ixx", "iyy", "izz"), vehicle.inertia_kgm2, strict=True):
        assert p(f"inertia/{axis}-slugs_ft2") * units.KGM2_PER_SLUGFT2 == pytest.approx(value, rel=1e-6)
    assert p("rotor/kf-N") == vehicle.kf_n
    assert p("rotor/ktau-Nm") == vehicle.ktau_nm
    # The XML's own unit scale for its external reactions must be the project's.
    assert p("rotor/lbf-per-N") == pytest.approx(1.0 / units.N_PER_LBF, rel=1e-9)
    assert p("rotor/lbfft-per-Nm") == pytest.approx(1.0 / units.NM_PER_LBFFT, rel=1e-9)
    assert p("metrics/Sw-sqft") * units.M2_PER_FT2 == pytest.approx(vehicle.drag_area_m2, rel=1e-6)
    assert p("accelerations/gravity-ft_sec2") * units.M_PER_FT == pytest.approx(9.796, rel=1e-5)


def test_rotor_geometry_is_gamma_of_eq10(vehicle):
    arm = vehicle.arm_length_m
    s = math.sqrt(2) / 2 * arm
    xs = [r.position_m[0] for r in vehicle.rotors]
    ys = [r.position_m[1] for r in vehicle.rotors]
    # Eq. 10 row 2 is y_j (torque about X_B), row 3 is -x_j (torque about Y_B), with l in every arm.
    assert ys == pytest.approx([0, -s, -arm, -s, 0, s, arm, s], abs=1e-9)
    assert [-x for x in xs] == pytest.approx([-arm, -s, 0, s, arm, s, 0, -s], abs=1e-9)
    assert [r.spin for r in vehicle.rotors] == [1, -1, 1, -1, 1, -1, 1, -1]


def test_hover_throttle_formula(vehicle):
    assert vehicle.hover_throttle == pytest.approx(2.132 * 9.796 / (8 * 28.0269), rel=1e-9)


def test_motor_lag_and_drag_are_stated(vehicle):
    assert vehicle.motor_tau_s == pytest.approx(0.020)
    assert vehicle.drag_area_m2 == pytest.approx(0.10)
    assert vehicle.arm_length_m == pytest.approx(0.30)


def test_missing_vehicle_is_named():
    with pytest.raises(aircraft_model.ModelError, match="no airframe 'nope' .the airframes are .*gyro200_x8"):
        aircraft_model.load("nope")


def test_open_loop_hover_at_mg_over_8kf_barely_drifts(vehicle):
    o = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9)
    assert o.state().throttles == pytest.approx((vehicle.hover_throttle,) * 8, abs=1e-12)
    o.step(3600)  # 10 s at 360 Hz
    s = o.state()
    assert np.linalg.norm(np.subtract(s.r, (0.0, 0.0, 2.0))) < 0.005
    assert np.linalg.norm(s.v) < 0.002
