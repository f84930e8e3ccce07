"""Allocation (Eqs. 9-14) and gains from the paper's specification."""

import math

import numpy as np
import pytest

from aircraft import model as aircraft_model
from controllers import gains
from controllers.allocation import Mixer, gamma_matrix


@pytest.fixture(scope="module")
def vehicle():
    return aircraft_model.load()


def test_gamma_times_pinv_is_identity(vehicle):
    mixer = Mixer(vehicle)
    assert mixer.gamma @ mixer.pinv == pytest.approx(np.eye(4), abs=1e-12)


def test_gamma_yaw_row_is_kappa(vehicle):
    g = gamma_matrix(vehicle)
    kappa = vehicle.ktau_nm / vehicle.kf_n
    assert g[0] == pytest.approx(np.ones(8))
    assert g[3] == pytest.approx(kappa * np.array([1, -1, 1, -1, 1, -1, 1, -1]))


def test_pure_thrust_gives_hover_throttle_on_every_rotor(vehicle):
    weight = vehicle.mass_kg * vehicle.world.g0_m_s2
    t = Mixer(vehicle).throttles(weight, (0.0, 0.0, 0.0))
    assert t == pytest.approx((vehicle.hover_throttle,) * 8)


def test_wrench_round_trip(vehicle):
    mixer = Mixer(vehicle)
    wrench = (22.0, 0.3, -0.2, 0.05)
    t = mixer.throttles(wrench[0], wrench[1:])
    assert mixer.wrench(t, vehicle.kf_n) == pytest.approx(wrench, abs=1e-9)


def test_throttles_saturate_to_unit_interval(vehicle):
    t = Mixer(vehicle).throttles(30.0, (40.0, 0.0, 0.0))  # far more roll torque than 8 rotors give
    assert all(0.0 <= x <= 1.0 for x in t) and max(t) == 1.0 and min(t) == 0.0


def test_gains_from_overshoot_and_peak_time():
    loop = gains.from_step_spec(0.02, 2.0)
    assert loop.overshoot == pytest.approx(0.02)
    assert loop.peak_time_s == pytest.approx(2.0)
    zeta = -math.log(0.02) / math.sqrt(math.pi**2 + math.log(0.02) ** 2)
    assert loop.zeta == pytest.approx(zeta) and loop.zeta == pytest.approx(0.7797, abs=1e-4)
    assert loop.kp == pytest.approx(loop.wn**2) and loop.kd == pytest.approx(2 * zeta * loop.wn)


def test_vehicle_gains_come_from_its_spec(vehicle):
    g = gains.position_gains(vehicle.spec)
    loop = gains.from_step_spec(vehicle.spec["position"]["overshoot"], vehicle.spec["position"]["peak_time_s"])
    assert (g.k1, g.k2, g.k3, g.k4) == (loop.kp, loop.kd, loop.kp, loop.kd)
    # the ramp lag the paper's law shows: k4 * lambda / k3, about 0.31 m at 0.5 m/s
    assert g.k4 * 0.5 / g.k3 == pytest.approx(0.311, abs=0.001)


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, 1.5])
def test_bad_overshoot_is_named(bad):
    with pytest.raises(ValueError, match="overshoot"):
        gains.from_step_spec(bad, 2.0)


@pytest.mark.parametrize("name", ["gyro200_x8", "iris"])
def test_the_written_out_allocation_gives_the_rows_loop_to_the_bit(name):
    model = aircraft_model.load(name)
    rng = np.random.default_rng(3)
    for without in (frozenset(), frozenset({2})) if name == "gyro200_x8" else (frozenset(),):
        mixer = Mixer(model, without=without)
        weight = model.mass_kg * model.world.g0_m_s2
        clipped_seen = False
        for _ in range(500):
            f = float(rng.uniform(0.0, 2.5 * weight))
            tau = tuple(float(x) for x in rng.normal(0.0, 0.6, 3))
            raw = [a * f + b * tau[0] + c * tau[1] + d * tau[2] for a, b, c, d in mixer._rows]  # pinv(Gamma) / kf
            got = mixer.throttles(f, tau)
            assert got == tuple(min(1.0, max(0.0, t)) for t in raw) and mixer.last == got
            clipped = any(not 0.0 <= t <= 1.0 for t in raw)
            clipped_seen |= clipped
            assert mixer.sent == (mixer.wrench_of(got) if clipped else (f, *tau))
        assert clipped_seen
