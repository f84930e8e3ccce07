"""bridge/units.py and bridge/frames.py against known values."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import frames, units


def test_unit_constants_known_values():
    assert units.ft_to_m(1.0) == 0.3048
    assert units.m_to_ft(0.3048) == pytest.approx(1.0)
    assert units.lbf_to_n(1.0) == pytest.approx(4.4482216152605)
    assert units.n_to_lbf(28.0269) == pytest.approx(6.30065, rel=1e-5)
    assert units.KG_PER_SLUG == pytest.approx(14.5939029, rel=1e-8)
    assert units.KGM2_PER_SLUGFT2 == pytest.approx(1.35581795, rel=1e-8)
    assert units.MPS_PER_KT == pytest.approx(0.514444, rel=1e-6)
    assert units.xml_to_si(12.0, "IN") == pytest.approx(0.3048)
    assert units.xml_to_si(1.0, "SLUG*FT2") == pytest.approx(1.35581795, rel=1e-8)


def test_unknown_xml_unit_is_named():
    with pytest.raises(ValueError, match="FURLONG"):
        units.xml_to_si(1.0, "FURLONG")


def test_enu_ned_and_body_axes():
    assert frames.enu_to_ned((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)
    assert frames.ned_to_enu(frames.enu_to_ned((1.0, 2.0, 3.0))) == (1.0, 2.0, 3.0)
    assert frames.flu_to_frd((1.0, 2.0, 3.0)) == (1.0, -2.0, -3.0)


def test_heading_and_yaw():
    assert frames.heading_ned_from_yaw_enu(0.0) == pytest.approx(math.pi / 2)  # facing east
    assert frames.heading_ned_from_yaw_enu(math.pi / 2) == pytest.approx(0.0)  # facing north
    assert frames.yaw_enu_from_heading_ned(math.pi) == pytest.approx(-math.pi / 2)  # south


def _apply(m, v):
    return tuple(sum(m[i][k] * v[k] for k in range(3)) for i in range(3))


def test_attitude_heading_east_maps_forward_to_east():
    r_ned = frames.euler_ned_to_matrix(0.0, 0.0, math.radians(90.0))
    r_enu = frames.attitude_ned_to_enu(r_ned)
    assert _apply(r_enu, (1.0, 0.0, 0.0)) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)  # forward = east
    assert _apply(r_enu, (0.0, 1.0, 0.0)) == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)  # left = north
    assert _apply(r_enu, (0.0, 0.0, 1.0)) == pytest.approx((0.0, 0.0, 1.0), abs=1e-12)  # up = up


def test_attitude_roll_right_tilts_thrust_to_the_right():
    # Heading north, roll 10 deg right-wing-down: the thrust axis leans east.
    r_enu = frames.attitude_ned_to_enu(frames.euler_ned_to_matrix(math.radians(10), 0.0, 0.0))
    up = _apply(r_enu, (0.0, 0.0, 1.0))
    assert up[0] == pytest.approx(math.sin(math.radians(10)))
    assert np.array(frames.attitude_enu_to_ned(r_enu)) == pytest.approx(
        np.array(frames.euler_ned_to_matrix(math.radians(10), 0, 0))
    )


@pytest.mark.parametrize("angles", [(0.1, -0.2, 0.3), (-0.5, 0.4, 5.0), (0.0, 0.0, 0.0)])
def test_euler_round_trip(angles):
    back = frames.matrix_ned_to_euler(frames.euler_ned_to_matrix(*angles))
    assert back[0] == pytest.approx(angles[0])
    assert back[1] == pytest.approx(angles[1])
    assert back[2] == pytest.approx(angles[2] % (2 * math.pi))


def test_tangent_frame_north_east_up():
    radius = 6378137.0
    tf = frames.LocalTangentFrame(math.radians(-23.2), math.radians(-45.9), radius)
    lat, lon, h = tf.to_geodetic((0.0, 100.0, 0.0))
    assert lat > math.radians(-23.2) and lon == pytest.approx(math.radians(-45.9))
    assert (lat - math.radians(-23.2)) * radius == pytest.approx(100.0, rel=1e-6)
    lat, lon, h = tf.to_geodetic((100.0, 0.0, 5.0))
    assert lon > math.radians(-45.9)
    assert h == pytest.approx(5.0, abs=1e-3)  # curvature: 100^2 / (2 R) = 0.8 mm
    for enu in [(12.5, -3.0, 2.0), (-400.0, 250.0, 30.0)]:
        assert tf.to_enu(*tf.to_geodetic(enu)) == pytest.approx(enu, abs=1e-6)


def test_compass_headings_as_enu_unit_vectors():
    assert frames.compass_unit(90.0) == (1.0, 0.0)  # east, exactly: Eq. 31's line
    assert frames.compass_unit(0.0) == (0.0, 1.0)
    assert frames.compass_unit(180.0) == (0.0, -1.0) and frames.compass_unit(270.0) == (-1.0, 0.0)
    e, n = frames.compass_unit(30.0)
    assert (e, n) == pytest.approx((0.5, math.sqrt(3) / 2))


def test_degrees_and_dege7_conversions_with_known_values():
    from bridge import mavlink_io
    from bridge.frames import LocalTangentFrame

    radius = 6378137.0
    f = LocalTangentFrame(math.radians(-23.2102), math.radians(-45.8757), radius)
    assert f.enu_of_degrees(-23.2102, -45.8757, 2.0) == pytest.approx((0.0, 0.0, 2.0), abs=1e-6)
    north = f.enu_of_degrees(-23.2102 + 1e-4, -45.8757, 0.0)  # 1e-4 deg of latitude: 11.13 m north
    assert north[1] == pytest.approx(radius * math.pi / 180 * 1e-4, rel=1e-6) and abs(north[0]) < 1e-6
    assert mavlink_io.to_deg_e7(-23.2102) == -232102000 and mavlink_io.from_deg_e7(-232102000) == pytest.approx(
        -23.2102
    )
    assert mavlink_io.to_deg_e7(mavlink_io.from_deg_e7(2**31 - 1)) == 2**31 - 1


def test_compass_degrees_to_enu_yaw_known_values():
    assert frames.yaw_enu_from_heading_deg(90.0) == pytest.approx(0.0)  # east
    assert frames.yaw_enu_from_heading_deg(0.0) == pytest.approx(math.pi / 2)  # north
    assert frames.yaw_enu_from_heading_deg(180.0) == pytest.approx(-math.pi / 2)  # south
    assert abs(frames.yaw_enu_from_heading_deg(270.0)) == pytest.approx(math.pi)  # west: +-pi, the same yaw


def test_tesla_to_gauss_and_the_isa_pressure():
    from bridge import units

    assert units.tesla_to_gauss(2.3e-5) == pytest.approx(0.23)
    assert units.isa_pressure_pa(0.0) == 101325.0
    assert units.isa_pressure_pa(1000.0) == pytest.approx(89874.6, abs=1.0)  # the ISA table's 1 km


def test_the_fused_attitude_is_the_composed_one_to_the_bit():
    rng = np.random.default_rng(7)
    for phi, theta, psi in rng.uniform(-4.0, 4.0, (500, 3)):
        composed = frames.attitude_ned_to_enu(frames.euler_ned_to_matrix(phi, theta, psi))
        assert frames.attitude_enu_from_euler_ned(phi, theta, psi) == composed


@settings(max_examples=300, deadline=None)
@given(st.floats(-1.5, 1.5), st.floats(-3.2, 3.2), st.floats(-100.0, 1e4))
def test_the_tangent_frame_is_its_ecef_difference_bit_for_bit(lat, lon, h):
    f = frames.LocalTangentFrame(math.radians(-23.2), math.radians(-45.9), 6371000.0)
    p, o = frames._ecef(lat, lon, h, f.radius), f._o
    dx, dy, dz = p[0] - o[0], p[1] - o[1], p[2] - o[2]
    e, n, u = f._e, f._n, f._u
    want = (e[0] * dx + e[1] * dy, n[0] * dx + n[1] * dy + n[2] * dz, u[0] * dx + u[1] * dy + u[2] * dz)
    assert f.to_enu(lat, lon, h) == want
