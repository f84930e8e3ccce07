"""Commanded flight through the real launcher in lockstep: deterministic, physical, and the same
as the analytical model's (the scenario's [[events]] carry the commands)."""

import json

import numpy as np
import pytest

from analysis import reference
from bridge import trajectory
from sil import launch
from sil import scenario as scenario_mod

pytestmark = pytest.mark.flight
STEERED = scenario_mod.SCENARIO_DIR / "steered_triangle.toml"


def _events(m, kind):
    """What the vehicles did (the scenario's own [[events]] have a period, not a vehicle)."""
    return [e for e in m["events"] if e["event"] == kind and "vehicle" in e]


def test_a_steered_flight_is_byte_identical_for_the_same_seed_with_link_faults(tmp_path):
    runs = [
        launch.run(
            scenario=STEERED,
            duration_s=45.0,
            seed=3,
            link_loss=0.05,
            link_delay_ms=20.0,
            out=tmp_path / name,
            plots=False,
            rrd=False,
        )
        for name in ("a", "b")
    ]
    assert all(r.returncode == 0 for r in runs), [r.error for r in runs]
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()
    a, b = (json.loads((tmp_path / n / "metrics.json").read_text()) for n in ("a", "b"))
    assert a["events"] == b["events"]


def test_the_sil_flies_the_commands_as_the_analytical_model_does(tmp_path):
    sil = launch.run(scenario=STEERED, out=tmp_path / "sil", plots=False, rrd=False)
    assert sil.returncode == 0, sil.error
    ref = reference.run(tmp_path / "ref", law=None, vehicles=None, scenario=STEERED)
    s = sil.metrics

    # the same modes at the same times, vehicle by vehicle
    def modes(m):
        return [(e["vehicle"], e["mode"], e["t_s"]) for e in _events(m, "mode")]

    assert modes(s) == modes(ref)
    assert [(1, "goto"), (1, "mission"), (3, "goto"), (3, "formation"), (1, "hold"), (1, "formation")] == [
        (v, mode) for v, mode, _ in modes(s)
    ]

    # each waypoint reached once, in order, within a few periods of the model's (drag and lag)
    def reached(m):
        return [(e["seq"], e["t_s"]) for e in _events(m, "mission_item_reached")]

    assert [q for q, _ in reached(s)] == [q for q, _ in reached(ref)] == [0, 1, 2]
    assert all(abs(ts - tr) < 0.5 for (_, ts), (_, tr) in zip(reached(s), reached(ref), strict=True))
    assert [(e["vehicle"], e["name"], e["value"]) for e in _events(s, "param")] == [
        (1, "POS_K1", 5.0),
        (2, "POS_K1", 5.0),
        (3, "POS_K1", 5.0),
    ]
    assert s["steady_error_m"] < 0.05 and ref["steady_error_m"] < 0.05  # back in the formation at the end


def test_land_touches_down_slowly_and_disarms(tmp_path):
    sc = tmp_path / "land.toml"
    sc.write_text('name = "land"\nduration_s = 14.0\n[[events]]\nat_s = 3.0\ncommand = "land"\n')
    res = launch.run(scenario=sc, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    (landed,) = _events(res.metrics, "landed")
    assert landed["vehicle"] == 1 and 6.0 < landed["t_s"] < 12.0
    rows = trajectory.read(tmp_path / "run" / "trajectory.csv")
    lead = rows["vehicle"] == 1
    t, z, vz = rows["t_s"][lead], rows["z_up_m"][lead], rows["vz_up_m_s"][lead]
    assert np.all(np.abs(vz) < 1.0)  # never faster than 1 m/s down: a landing, not a crash
    after = t > landed["t_s"] + 0.1
    assert np.all(z[after] < 0.3) and np.all(rows["T1"][lead][after] == 0.0)  # on the ground, motors off
    last = rows["t_s"] == rows["t_s"].max()
    assert np.all(rows["z_up_m"][last & ~lead] < 0.5)  # the followers, in formation, came down with it
