"""The analytical reference model flies the paper's laws as specified."""

import json

import numpy as np
import pytest

from aircraft import model as aircraft_model
from analysis import reference
from bridge import trajectory
from sil import metrics
from sil import scenario as scenario_mod


def _fly(sc, **kw):
    rows = []
    m = reference.fly(sc, rows=rows, **kw)
    return m, _parse(rows)


def _parse(rows):
    return trajectory.read_lines(rows, len(aircraft_model.load().rotors))


def test_the_rigid_body_derivative_is_the_papers_equations():
    """Eqs. 1-6 with known values: a rolled body's thrust, Euler's equations, the
    quaternion's rate, and drag against the air (ENU, FLU, SI)."""
    mass, inertia = np.array([2.0, 2.0]), np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
    bodies = reference.RigidBodies(
        mass, inertia, 9.8, drag_area=np.array([0.0, 0.1]), wind_enu=np.array([0.0, 0.0, 0.0])
    )
    x = np.zeros((2, 13))
    half = np.radians(30.0) / 2
    x[0, 6:10] = [np.cos(half), np.sin(half), 0.0, 0.0]  # rolled 30 deg about the body's X
    x[1, 6] = 1.0
    x[1, 3:6] = [2.0, 0.0, 0.0]  # 2 m/s east in still air
    x[1, 10:13] = [1.0, 2.0, 3.0]
    wrench = np.array([[20.0, 0.0, 0.0, 0.0], [19.6, 0.0, 0.0, 0.0]])
    d = bodies.deriv(x, wrench)
    # r'' = f/m R e3 - g e3: the rolled thrust pushes south (-Y) and holds less than g
    assert d[0, 3:6] == pytest.approx([0.0, -10.0 * np.sin(np.radians(30.0)), 10.0 * np.cos(np.radians(30.0)) - 9.8])
    assert d[1, 0:3] == pytest.approx([2.0, 0.0, 0.0])
    # level, f = m g: only drag, 1/2 rho A |v| v / m against the motion
    assert d[1, 3:6] == pytest.approx([-0.5 * 1.225 * 0.1 * 2.0 * 2.0 / 2.0, 0.0, 0.0])
    # q' = 1/2 q (x) [0, w] at the identity
    assert d[1, 6:10] == pytest.approx([0.0, 0.5, 1.0, 1.5])
    # I w' = -w x (I w): I w = (1, 4, 9), w x I w = (6, -6, 2)
    assert d[1, 10:13] == pytest.approx([-6.0, 3.0, -2.0 / 3.0])
    # and a 90 deg yaw turns the body's X (forward) onto north
    q = np.array([[np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]])
    assert reference.quat_to_matrix(q)[0] @ np.array([1.0, 0.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0])


def test_altitude_step_has_specified_overshoot_and_peak_time():
    # A 0.5 m altitude step, unsaturated: f = m (g + k1 0.5) = 27.6 N < f_max = 40 N.
    sc = scenario_mod.from_dict(
        {
            "vehicles": 1,
            "duration_s": 6.0,
            "formation": {"speed_m_s": 0.0, "altitude_m": 2.5},
            "initial": {"positions_m": [[0.0, 0.0, 2.0]]},
        }
    )
    m, traj = _fly(sc)
    assert m["thrust_max_n"] < 40.0 and m["thrust_min_n"] > 2.0
    z, t = traj["z_up_m"], traj["t_s"]
    k = int(np.argmax(z))
    overshoot = (z[k] - 2.5) / 0.5
    assert overshoot == pytest.approx(0.02, abs=0.005)
    assert t[k] == pytest.approx(2.0, abs=0.1)


@pytest.fixture(scope="module")
def paper_scenario():
    return scenario_mod.load()


def test_tracking_law_settles_within_5_s_below_2_cm_and_keeps_constraints(paper_scenario):
    m, traj = _fly(paper_scenario)
    assert m["law"] == "tracking"
    assert m["settle_time_s"] < 5.0
    assert m["steady_error_m"] < 0.02
    assert m["max_tilt_deg"] <= 30.0
    assert 2.0 <= m["thrust_min_n"] and m["thrust_max_n"] <= 40.0
    t, ia = trajectory.formation_error(traj)
    assert metrics.steady_error(t, ia) == pytest.approx(m["steady_error_m"], abs=1e-5)


def test_paper_law_lags_a_ramp_by_k4_lambda_over_k3(paper_scenario):
    m, traj = _fly(scenario_mod.with_overrides(paper_scenario, law="paper"))
    g = m["gains"]
    predicted = g["k4"] * dict(paper_scenario.leader)["speed_m_s"] / g["k3"]
    late = traj["t_s"] >= traj["t_s"].max() - 5.0
    for v in (1, 2, 3):
        sel = late & (traj["vehicle"] == v)
        lag_own_command = np.mean(traj["xd_east_m"][sel] - traj["x_east_m"][sel])
        assert lag_own_command == pytest.approx(predicted, rel=0.05)
    # followers are commanded from the lagging leader: twice the lag from their slots
    lags = reference.ramp_lag(traj, paper_scenario)
    assert lags[1] == pytest.approx(predicted, rel=0.05)
    assert lags[2] == pytest.approx(2 * predicted, rel=0.05)
    assert m["steady_error_m"] == pytest.approx(5 * predicted, rel=0.05)


def test_v_formation_for_more_vehicles(paper_scenario):
    sc = scenario_mod.with_overrides(paper_scenario, vehicles=7, duration_s=12.0)
    m, traj = _fly(sc)
    assert m["steady_error_m"] < 0.02 * 7 / 3
    assert m["max_tilt_deg"] <= 30.0


def test_cli_writes_metrics_and_trajectory(tmp_path):
    assert reference.main(["--law", "tracking", "--vehicles", "2", "--duration", "3", "--out", str(tmp_path)]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("steady_error_m", "settle_time_s", "settle_band_m", "law", "gains"):
        assert key in m
    assert set(m["gains"]) >= {"k1", "k2", "k3", "k4"}
    traj = trajectory.read(tmp_path / "trajectory.csv")
    assert set(np.unique(traj["vehicle"]).astype(int)) == {1, 2}
    assert len(traj["t_s"]) == 2 * (3 * 90 + 1)


def test_cli_names_a_bad_option(tmp_path, capsys):
    assert reference.main(["--vehicles", "0", "--out", str(tmp_path)]) == 2
    assert "vehicles" in capsys.readouterr().err
