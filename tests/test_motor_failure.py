"""Motor failure as a fault: a rotor that stops gives no thrust; the octocopter detects it from
its own motion (controllers/rotor_watch.py), re-allocates over the rotors left and keeps its
slot; the Iris quad cannot, and crashes. In the model, in the FDM and in the SIL (lockstep)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from aircraft import model as aircraft_model
from analysis import reference
from bridge.mavlink_io import parser
from bridge.tlog import _records
from controllers.allocation import AllocationError, Mixer, gamma_matrix
from nodes.fdm import Multirotor
from sil import launch
from sil import scenario as scenario_mod

X8 = aircraft_model.load("gyro200_x8")
IRIS = aircraft_model.load("iris")


@pytest.mark.parametrize("rotor", range(1, 9))
def test_the_x8_allocates_over_seven_rotors_and_commands_the_failed_one_nothing(rotor):
    mixer = Mixer(X8, without={rotor})
    assert mixer.gamma[:, rotor - 1] == pytest.approx(np.zeros(4))
    assert gamma_matrix(X8) @ mixer.pinv == pytest.approx(np.eye(4), abs=1e-9)  # the other seven make any wrench
    wrench = (X8.mass_kg * X8.world.g0_m_s2, (0.05, -0.03, 0.01))
    t = mixer.throttles(*wrench)
    assert t[rotor - 1] == 0.0
    got = gamma_matrix(X8) @ (np.array(t) * X8.kf_n)
    assert got == pytest.approx([wrench[0], *wrench[1]], abs=1e-9)


def test_a_quad_without_a_rotor_cannot_allocate_and_the_error_says_why():
    with pytest.raises(AllocationError, match="iris without rotor.s. 3 has 3 rotors"):
        Mixer(IRIS, without={3})
    with pytest.raises(ValueError, match="rotors 1 to 4, not 5"):
        Mixer(IRIS, without={5})


def test_a_failed_rotor_in_the_fdm_spins_down_whatever_it_is_commanded():
    fdm = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9)
    with pytest.raises(ValueError, match="rotors 1 to 8, not 9"):
        fdm.fail_rotor(9)
    fdm.fail_rotor(3)
    for _ in range(90):
        fdm.set_throttles([0.6] * 8)
        fdm.step(4)
    thr = fdm.state().throttles
    assert thr[2] < 0.01 and min(thr[:2] + thr[3:]) > 0.55


@pytest.mark.parametrize("rotor", range(1, 9))
def test_the_watch_names_the_failed_rotor_in_the_model_and_nothing_before(rotor):
    sc = scenario_mod.with_overrides(scenario_mod.load(), duration_s=6.0, motor_failures=[(2, rotor, 4.0)])
    m = reference.fly(sc)
    found = [e for e in m["vehicle_events"] if e["event"] == "motor_failure_detected"]
    assert [(e["vehicle"], e["rotor"], e["reallocated"]) for e in found] == [(2, rotor, True)]
    assert 4.0 < found[0]["t_s"] < 4.1  # within a tenth of a second (the confirm periods are 33 ms)
    assert not [e for e in m["vehicle_events"] if e["event"] == "crash"]
    assert m["max_tilt_deg"] < 35.0


@pytest.mark.parametrize("name", ["paper_triangle", "figure8"])
@pytest.mark.parametrize("airframe", ["gyro200_x8", "iris"])
def test_no_rotor_is_judged_failed_in_healthy_flights_with_wind_and_drag(name, airframe):
    # the start's climb and turn-in, and the figure eight's turns (every scenario and both
    # airframes were checked by hand, with and without drag: no detection)
    sc = scenario_mod.with_overrides(
        scenario_mod.load(scenario_mod.SCENARIO_DIR / f"{name}.toml"),
        vehicle=airframe,
        wind_speed_m_s=4.0,
        duration_s=12.0,
    )
    m = reference.fly(sc, drag=True)
    assert [e for e in m["vehicle_events"] if e["event"].startswith("motor")] == []


def test_scenario_and_option_errors_name_what_was_wrong():
    base = scenario_mod.load().to_dict()

    def events(*evs):
        return scenario_mod.from_dict(dict(base, events=list(evs)), source="t.toml")

    sc = events({"at_s": 8.0, "motor_failure": {"vehicle": 2, "rotor": 3}})
    assert sc.motor_failures_for(2) == ((8.0, 3),) and sc.motor_failures_for(1) == ()
    for ev, words in (
        ({"at_s": 8, "motor_failure": {"vehicle": 2}}, "needs vehicle and rotor"),
        ({"at_s": 8, "motor_failure": {"vehicle": 2, "rotor": 3, "why": 1}}, "why"),
        ({"at_s": 8, "motor_failure": {"vehicle": 4, "rotor": 3}}, "the fleet has 3"),
        ({"at_s": 8, "motor_failure": {"vehicle": 2, "rotor": 9}}, "rotors 1 to 8"),
        ({"at_s": 8, "motor_failure": {"vehicle": 0, "rotor": 3}}, "vehicle"),
    ):
        with pytest.raises(scenario_mod.ScenarioError, match=words):
            events(ev)
    assert scenario_mod.motor_failure_option("2:3@8.5") == (2, 3, 8.5)
    for bad in ("2:3", "2@8", "a:3@8", "0:3@8", "2:3@-1", "2:3@nan"):
        with pytest.raises(scenario_mod.ScenarioError, match="V:R@T"):
            scenario_mod.motor_failure_option(bad)
    with pytest.raises(scenario_mod.ScenarioError, match="rotors 1 to 4"):
        scenario_mod.with_overrides(scenario_mod.load(), vehicle="iris", motor_failures=[(2, 5, 8.0)])


def _launch(tmp_path, *args):
    out = tmp_path / "run"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--duration",
            "14",
            "--no-plots",
            "--no-rrd",
            "--check",
            "--out",
            str(out),
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=240,
    )
    return res, out, json.loads((out / "metrics.json").read_text())


def _texts(tlog):
    p = parser()
    return [
        msg.text for _, pkt in _records(tlog) for msg in (p.parse_buffer(pkt) or []) if msg.get_type() == "STATUSTEXT"
    ]


@pytest.mark.flight
def test_the_octocopter_flies_on_seven_rotors_in_the_sil(tmp_path):
    """The README's and docs/robustness.md's figures: found in 44 ms, the slot kept within
    0.014 m, tilt 1.4 deg (a lockstep flight: the same on any host)."""
    res, out, m = _launch(tmp_path, "--motor-failure", "2:3@8")
    assert res.returncode == 0, res.stdout + res.stderr
    [f] = m["motor_failures"]
    assert (f["vehicle"], f["rotor"], f["t_s"], f["injected"], f["reallocated"]) == (2, 3, 8.0, True, True)
    assert 0.040 <= f["after_s"] <= 0.050  # 44 ms: the period it stops in, then three to confirm
    assert f["max_slot_error_after_m"] <= 0.0145 and f["max_tilt_after_deg"] <= 1.45 and f["min_height_after_m"] > 1.9
    assert f["back_in_band_s"] == 0.0  # it never left the settle band
    assert m["crashes"] == []
    assert "MOTOR FAILURE: vehicle 2 rotor 3 failed at 8.00 s, detected" in res.stdout
    assert "[pass] motor failures" in res.stdout
    assert any("V2 motor 3 failed at" in t and "flying on 7 rotors" in t for t in _texts(out / "vehicle2.tlog"))
    sim = json.loads((out / "sim2.json").read_text())
    assert sim["motor_failures"] == [{"t_s": 8.0, "event": "motor_failure", "rotor": 3}]
    again = launch.run(duration_s=14.0, out=tmp_path / "again", plots=False, rrd=False, motor_failures=["2:3@8"])
    assert (tmp_path / "again" / "trajectory.csv").read_bytes() == (out / "trajectory.csv").read_bytes()
    assert again.metrics["motor_failures"] == m["motor_failures"]


@pytest.mark.flight
def test_the_quad_cannot_and_is_reported_as_a_crash(tmp_path):
    """The README's figures: found as fast (44 ms), and a crash 0.58 s after the failure."""
    res, out, m = _launch(tmp_path, "--vehicle", "iris", "--motor-failure", "2:3@8")
    assert res.returncode == 1, res.stdout + res.stderr  # flown to the end, the check failed
    [f] = m["motor_failures"]
    assert (f["vehicle"], f["rotor"], f["reallocated"]) == (2, 3, False) and 0.040 <= f["after_s"] <= 0.050
    assert [c["vehicle"] for c in m["crashes"]] == [2] and 0.55 <= m["crashes"][0]["t_s"] - 8.0 <= 0.61
    assert "could not re-allocate" in res.stdout and "CRASH: vehicle 2 at t =" in res.stdout
    assert "[FAIL] crashes: 1 (<= 0)" in res.stdout
    assert any("V2 motor 3 FAILED" in t and "cannot fly on" in t for t in _texts(out / "vehicle2.tlog"))


@pytest.mark.flight
def test_no_rotor_is_judged_failed_in_severe_turbulence_in_the_sil(tmp_path):
    ok = launch.run(duration_s=8.0, wind_speed=4.0, turbulence="severe", out=tmp_path / "fine", plots=False, rrd=False)
    assert ok.metrics["motor_failures"] == [] and ok.metrics["crashes"] == []
    assert not any(name == "motor failures" for name, _, _ in ok.checks)
