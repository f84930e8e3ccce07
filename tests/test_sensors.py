"""Sensor models, the EKF, and formations flown on estimates."""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis import reference
from bridge import frames, trajectory, xplane
from controllers import estimators, sensors
from controllers import scenario as core
from controllers.sensors import PROFILES, SensorFault, SensorSuite, Truth
from nodes import sensorwire
from sil import metrics

ROOT = Path(__file__).resolve().parents[1]
LEVEL = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
G = 9.796


def _hover(t, r=(1.0, 2.0, 3.0)):
    return Truth(t, r, (0.0, 0.0, 0.0), LEVEL, (0.0, 0.0, 0.0), (0.0, 0.0, G))


def _fly(suite, periods, rate=90.0):
    return [suite.sample(k, _hover(k / rate)) for k in range(periods)]


# --- the models -----------------------------------------------------------------------------


def test_the_same_seed_gives_the_same_readings_and_another_seed_others():
    a = _fly(SensorSuite(PROFILES["gnss"], 7, 2, 90.0), 200)
    b = _fly(SensorSuite(PROFILES["gnss"], 7, 2, 90.0), 200)
    c = _fly(SensorSuite(PROFILES["gnss"], 8, 2, 90.0), 200)
    d = _fly(SensorSuite(PROFILES["gnss"], 7, 3, 90.0), 200)  # another vehicle: its own noise
    assert a == b
    assert a != c and a != d


def test_imu_white_noise_has_the_datasheet_density():
    spec = sensors.SensorSpec(
        "t",
        imu=sensors.ImuSpec(accel_bias_walk_m_s3_rthz=0.0, gyro_bias_walk_rad_s2_rthz=0.0),
        mocap=sensors.MocapSpec(),
    )
    suite = SensorSuite(spec, 1, 1, 90.0)
    rd = _fly(suite, 4000)
    f = np.array([r.imu.f for r in rd])
    w = np.array([r.imu.w for r in rd])
    # sigma of a period's mean = density * sqrt(rate)
    assert np.std(f, axis=0) == pytest.approx([6.9e-4 * math.sqrt(90.0)] * 3, rel=0.08)
    assert np.std(w, axis=0) == pytest.approx([4.9e-5 * math.sqrt(90.0)] * 3, rel=0.08)
    # the mean is the truth plus the turn-on bias the suite drew
    assert np.mean(f, axis=0) == pytest.approx(np.array([0.0, 0.0, G]) + suite.accel_bias, abs=2e-4)


def test_gnss_rate_latency_and_its_correlated_error():
    suite = SensorSuite(PROFILES["gnss"], 3, 1, 90.0)
    rd = _fly(suite, 90 * 40)
    fixes = [(r.t, r.gnss) for r in rd if r.gnss is not None]
    assert len(fixes) == 5 * 40  # 5 Hz
    t, g = fixes[10]
    assert g.t_valid == pytest.approx(t - 10 / 90.0)  # 0.11 s, to the nearest period
    assert g.fix_type == 3 and g.satellites == 12
    err = np.array([g.r for _, g in fixes]) - (1.0, 2.0, 3.0)
    # a Gauss-Markov error with a 60 s correlation time: its step from fix to fix is small
    assert np.std(np.diff(err[:, 0])) < 0.2 * 2.12
    starts = np.array([SensorSuite(PROFILES["gnss"], s, 1, 90.0).gnss_error for s in range(400)])
    assert np.std(starts, axis=0) == pytest.approx([2.12, 2.12, 3.5], rel=0.15)  # stationary from the start


def test_a_gnss_outage_loses_the_fix_for_its_length_and_faults_are_recorded():
    faults = (SensorFault(1.0, "gnss_outage", 2.0), SensorFault(4.0, "gnss_jump", (3.0, 0.0, 0.0)))
    suite = SensorSuite(PROFILES["rtk"], 0, 2, 90.0, faults)
    rd = _fly(suite, 90 * 5)
    fix = {round(r.t, 3): r.gnss for r in rd if r.gnss is not None}
    assert fix[0.5].fix_type == 6 and fix[1.5].fix_type == 1 and math.isnan(fix[1.5].r[0])
    assert fix[3.1].fix_type == 6
    assert fix[4.5].r[0] - 1.0 == pytest.approx(3.0, abs=0.1)  # the jump, decaying over 30 s
    assert [e["event"] for e in suite.events] == ["gnss_outage", "gnss_jump"]
    assert suite.events[0]["t_s"] == 1.0 and suite.events[0]["duration_s"] == 2.0


def test_the_magnetometer_points_at_the_declination():
    suite = SensorSuite(PROFILES["gnss"], 0, 1, 90.0)
    m = next(r.mag for r in _fly(suite, 5) if r.mag is not None)
    # level and facing east, body FLU is world ENU: the field's bearing, clockwise from north
    assert math.degrees(math.atan2(m.field_t[0], m.field_t[1])) == pytest.approx(-21.5, abs=3.0)
    assert m.field_t[2] > 0  # inclination -37 deg: the field points up, south of the equator


# --- on the wire ----------------------------------------------------------------------------


def test_readings_cross_the_sim_link_in_xplane_records():
    suite = SensorSuite(PROFILES["gnss"], 0, 1, 90.0)
    rd = suite.sample(0, _hover(0.0))
    packet = xplane.encode_state(0.0, 0.0, (1.0, 2.0, 3.0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.5,) * 8)
    packet += sensorwire.records(rd, G)
    s = xplane.decode_state(packet)
    assert s.r == (1.0, 2.0, 3.0)
    assert xplane.REC_GLOAD in s.sensors and s.sensors[xplane.REC_GLOAD][4] == pytest.approx(1.0, abs=0.02)
    back = sensorwire.readings(0.0, s.sensors, G)
    assert back.imu.f == pytest.approx(rd.imu.f, abs=1e-5)
    assert back.gnss.r == pytest.approx(rd.gnss.r, abs=1e-5) and back.gnss.fix_type == 3
    assert back.gnss.t_valid == pytest.approx(rd.gnss.t_valid, abs=1e-6)
    assert back.mag.field_t == pytest.approx(rd.mag.field_t, rel=1e-6)
    assert back.baro.height_m == pytest.approx(rd.baro.height_m, abs=1e-5)
    assert xplane.decode_state(packet[: -len(sensorwire.records(rd, G))]).sensors is None  # truth: as before


# --- the scenario ---------------------------------------------------------------------------


def test_sensors_and_estimator_in_a_scenario():
    sc = core.from_dict({"sensors": {"profile": "gnss", "gnss": {"horizontal_sigma_m": [0.5, 1.0, 1.5]}}})
    assert sc.estimator == "ekf" and [sc.sensors_for(i).gnss.horizontal_sigma_m for i in (1, 2, 3)] == [0.5, 1.0, 1.5]
    assert core.from_dict(sc.to_dict()) == sc
    assert core.from_dict({}).estimator == "truth" and "sensors" not in core.from_dict({}).to_dict()
    d = core.from_dict({}).to_dict()
    core.set_field(d, "sensors.profile", "rtk")
    core.set_field(d, "sensors.gnss.horizontal_sigma_m", 0.02)
    assert core.from_dict(d).sensors_for(2).gnss.horizontal_sigma_m == 0.02


@pytest.mark.parametrize(
    "table, says",
    [
        ({"sensors": {"profile": "gps"}}, "[sensors] profile must be one of truth, mocap, rtk, gnss"),
        ({"sensors": {"profile": "rtk", "gnss": {"sigma_m": 1}}}, "[sensors.gnss]: unknown key 'sigma_m'"),
        ({"sensors": {"profile": "rtk", "gnss": {"rate_hz": 0}}}, "[sensors.gnss] rate_hz must be > 0"),
        ({"sensors": {"gnss": {"rate_hz": 5}}}, "the profile 'truth' carries no sensors"),
        ({"sensors": {"profile": ["rtk", "gnss"]}}, "[sensors] profile lists 2 values for 3 vehicles"),
        ({"estimator": "ekf"}, "the vehicles carry no sensors"),
        ({"sensors": {"profile": "rtk"}, "estimator": "truth"}, 'name = "truth" reads the true state'),
        ({"sensors": {"profile": "rtk"}, "estimator": {"name": "ekf", "gain": 1}}, "ekf has no key 'gain'"),
        ({"sensors": {"profile": "rtk"}, "estimator": "nope"}, "no estimator 'nope'"),
        ({"events": [{"at_s": 1, "gnss_jump_m": [1, 2]}]}, "events[0] gnss_jump_m must be [x, y, z]"),
    ],
)
def test_bad_sensor_tables_are_named(table, says):
    with pytest.raises(core.ScenarioError) as err:
        core.from_dict(table)
    assert says in str(err.value)


def test_the_estimator_registry_takes_module_class():
    assert estimators.names()[:2] == ("truth", "ekf")
    sc = core.from_dict({"sensors": {"profile": "mocap"}, "estimator": "controllers.ekf:Ekf"})
    assert sc.estimator == "controllers.ekf:Ekf"


# --- the filter, in the analytical model (the same step as the SIL) ------------------------


@pytest.mark.parametrize("profile, rms_below", [("mocap", 0.002), ("rtk", 0.04)])
def test_the_ekf_tracks_the_truth(profile, rms_below):
    m = reference.fly(core.from_dict({"sensors": {"profile": profile}, "duration_s": 5.0}))
    assert m["estimator"] == "ekf"
    assert m["estimation_error_rms_m"] < rms_below


def test_chi_square_quantiles():
    assert metrics.chi2_quantile(0.975, 3) == pytest.approx(9.3484, abs=1e-3)
    assert metrics.chi2_quantile(0.025, 3) == pytest.approx(0.2158, abs=1e-3)
    lo, hi = metrics.nees_band(20)
    assert (lo, hi) == pytest.approx((40.482 / 20, 83.298 / 20), abs=2e-3)


def test_nees_of_a_consistent_estimate_is_its_dof():
    rng = np.random.default_rng(0)
    P = ((0.04, 0.01, 0.0), (0.01, 0.09, 0.0), (0.0, 0.0, 0.25))
    e = rng.multivariate_normal(np.zeros(3), np.array(P), 20000)
    assert np.mean([frames.nees3(x, P) for x in e]) == pytest.approx(3.0, abs=0.06)


# --- flights in the SIL ---------------------------------------------------------------------


def _launch(tmp_path, name, scenario: str, *args):
    path = tmp_path / f"{name}.toml"
    path.write_text(scenario)
    out = tmp_path / name
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--scenario",
            str(path),
            "--out",
            str(out),
            "--no-plots",
            "--no-rrd",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return out, json.loads((out / "metrics.json").read_text())


RTK_SHORT = 'duration_s = 3.0\n[sensors]\nprofile = "rtk"\n'


@pytest.mark.flight
def test_an_rtk_flight_is_the_same_bytes_for_a_seed_and_another_for_another(tmp_path):
    a, ma = _launch(tmp_path, "a", RTK_SHORT)
    b, _ = _launch(tmp_path, "b", RTK_SHORT)
    c, _ = _launch(tmp_path, "c", "seed = 1\n" + RTK_SHORT)
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()
    for i in (1, 2, 3):
        assert (a / f"vehicle{i}.est").read_bytes() == (b / f"vehicle{i}.est").read_bytes()
    assert (a / "trajectory.csv").read_bytes() != (c / "trajectory.csv").read_bytes()
    traj = trajectory.read(a / "trajectory.csv")
    err = np.hypot(np.hypot(traj["xe_east_m"] - traj["x_east_m"], traj["ye_north_m"] - traj["y_north_m"]),
                   traj["ze_up_m"] - traj["z_up_m"])  # fmt: skip
    assert 0.0 < np.max(err) < 0.15  # the estimate is not the truth, and near it
    assert ma["estimation_error_rms_m"] == pytest.approx(float(np.sqrt(np.mean(err**2))), rel=1e-3)
    assert ma["estimator"] == "ekf" and ma["sensors"] == {"profile": "rtk"}
    assert 0.5 < ma["nees"]["mean"] < 20


@pytest.mark.flight
def test_a_follower_rides_out_a_gnss_outage(tmp_path):
    out, m = _launch(
        tmp_path,
        "outage",
        'duration_s = 12.5\n[sensors]\nprofile = "rtk"\n[[events]]\nat_s = 2.0\ngnss_outage_s = 5.0\nvehicle = 2\n',
    )
    assert m["crashes"] == []
    assert [e for e in m["events"] if e["event"] == "gnss_outage"] == [
        {"t_s": 2.0, "event": "gnss_outage", "duration_s": 5.0, "vehicle": 2}
    ]
    traj = trajectory.read(out / "trajectory.csv")
    v2 = traj["vehicle"] == 2
    t = traj["t_s"][v2]
    err = np.sqrt(sum((traj[f"{a}e_{b}"][v2] - traj[f"{a}_{b}"][v2]) ** 2 for a, b in
                      (("x", "east_m"), ("y", "north_m"), ("z", "up_m"))))  # fmt: skip
    before = np.max(err[(t > 0.5) & (t < 2.0)])
    during = np.max(err[(t > 2.0) & (t < 7.0)])
    assert during > before  # dead reckoning on the IMU: the estimate drifts
    assert np.max(err[(t >= 12.0)]) < 0.1  # back within 0.1 m 5 s after the outage


@pytest.mark.flight
def test_a_ground_station_sees_what_each_vehicle_knows(tmp_path):
    """pymavlink reads the flight's tlog: LOCAL_POSITION_NED (to the followers and to the
    ground station) is the estimate, GPS_RAW_INT the RTK model's fix, HIGHRES_IMU the IMU's
    reading and ESTIMATOR_STATUS the filter's health."""
    from pymavlink import mavutil

    out, _ = _launch(tmp_path, "gcs", 'duration_s = 3.0\n[sensors]\nprofile = "rtk"\n')
    traj = trajectory.read(out / "trajectory.csv")
    est = {
        (int(v), round(float(t), 3)): (x, y, z, xt, yt, zt)
        for v, t, x, y, z, xt, yt, zt in zip(
            traj["vehicle"], traj["t_s"], traj["xe_east_m"], traj["ye_north_m"], traj["ze_up_m"],
            traj["x_east_m"], traj["y_north_m"], traj["z_up_m"], strict=True,
        )
    }  # fmt: skip
    rates = {
        (int(v), round(float(t), 3)): p for v, t, p in zip(traj["vehicle"], traj["t_s"], traj["p_rad_s"], strict=True)
    }
    conn = mavutil.mavlink_connection(str(out / "flight.tlog"))
    seen: dict[str, int] = {}
    tangent = core.from_dict({}).tangent_frame()
    while (m := conn.recv_match()) is not None:
        kind, v = m.get_type(), m.get_srcSystem()
        seen[kind] = seen.get(kind, 0) + 1
        if kind == "LOCAL_POSITION_NED":
            x, y, z, xt, yt, zt = est[(v, round(m.time_boot_ms / 1e3, 3))]
            assert (m.x, m.y, m.z) == pytest.approx((y, x, -z), abs=1e-4)  # north, east, down of the estimate
            assert (m.x, m.y, m.z) != pytest.approx((yt, xt, -zt), abs=1e-4)  # not the truth
        elif kind == "GPS_RAW_INT":
            assert m.fix_type == mavutil.mavlink.GPS_FIX_TYPE_RTK_FIXED and m.satellites_visible == 24
            assert m.h_acc == 9 and m.v_acc == 15 and m.eph == 60  # mm, mm, HDOP x 100
            lat, lon, _ = tangent.to_geodetic(est[(v, round(m.time_usec / 1e6, 3))][3:])
            assert m.lat * 1e-7 == pytest.approx(math.degrees(lat), abs=1e-6)  # about 0.1 m
            assert m.lon * 1e-7 == pytest.approx(math.degrees(lon), abs=1e-6)
        elif kind == "HIGHRES_IMU":
            assert m.zacc == pytest.approx(-G, abs=3.0)  # FRD: a hovering vehicle's specific force is up
            p_true = rates[(v, round(m.time_usec / 1e6, 3))]
            assert m.xgyro == pytest.approx(p_true, abs=0.5)  # the period's mean, plus noise and bias
            assert m.fields_updated & 0b111111 == 0b111111 and m.pressure_alt == pytest.approx(2.0, abs=1.0)
        elif kind == "ESTIMATOR_STATUS":
            assert m.flags & 1 and m.pos_horiz_accuracy < 0.05 and m.pos_vert_accuracy < 0.05
    assert seen.get("HIGHRES_IMU", 0) > 10 and seen.get("ESTIMATOR_STATUS", 0) > 10 and seen["GPS_RAW_INT"] > 10


def test_a_sweep_sweeps_the_sensors_fields():
    from analysis import sweep_spec

    sw = sweep_spec.from_dict(
        {
            "scenario": "paper_triangle",
            "grid": {"sensors.profile": ["rtk", "gnss"], "sensors.gnss.horizontal_sigma_m": [0.5, 1.0]},
        }
    )
    got = sorted(
        (sc["sensors"]["profile"], sc["sensors"]["gnss"]["horizontal_sigma_m"])
        for sc in (sw.scenario_dict(p) for p in sw.check())
    )
    assert got == [("gnss", 0.5), ("gnss", 1.0), ("rtk", 0.5), ("rtk", 1.0)]
    flown = core.from_dict(sw.scenario_dict(sw.check()[0]))
    assert flown.estimator == "ekf" and flown.sensors_for(3).gnss.horizontal_sigma_m in (0.5, 1.0)


def test_the_first_fix_and_frame_are_never_dropped():
    """The filter starts from the first position: a dropout never takes it (even at p ~ 1)."""
    for kind, spec in (("gnss", sensors.GnssSpec(dropout=0.999)), ("mocap", sensors.MocapSpec(dropout=0.999))):
        profile = PROFILES["gnss" if kind == "gnss" else "mocap"]
        suite = SensorSuite(dataclasses.replace(profile, **{kind: spec}), 0, 1, 90.0)
        rd = _fly(suite, 90)
        first = getattr(rd[0], kind)
        assert first is not None and (kind == "mocap" or first.fix_type == 3)
        later = [getattr(r, kind) for r in rd[1:]]
        lost = [x for x in later if x is None or (kind == "gnss" and x.fix_type == 1)]
        assert len(lost) > 0.9 * len([x for x in later if x is not None or kind == "mocap"])
