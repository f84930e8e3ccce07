"""Honest realtime: whether the host held the control rate, from the sim nodes' own tick reports.

No clock here: the reports are made up, or come from a flight whose timing is not judged.
"""

import pytest

from bridge import launch, runfolder
from bridge.scenario import Expect


def _sim(ticks, missed, p99, worst):
    return {"ticks": ticks, "missed_deadlines": missed, "tick_lateness_ms": {"p50": 0.1, "p99": p99, "max": worst}}


def test_a_host_that_keeps_up_is_ok_and_one_that_does_not_is_named():
    good = runfolder.realtime_health([_sim(900, 0, 1.2, 4.0), _sim(900, 0, 1.5, 6.0)])
    assert good["ok"] and good["missed_pct"] == 0.0 and good["p99_lateness_ms"] == 1.5 and good["max_lateness_ms"] == 6.0
    bad = runfolder.realtime_health([_sim(900, 0, 1.2, 4.0), _sim(900, 20, 44.0, 300.0)])
    assert not bad["ok"] and bad["missed_pct"] == pytest.approx(100 * 20 / 1800) and bad["p99_lateness_ms"] == 44.0
    late = runfolder.realtime_health([_sim(900, 0, 7.0, 9.0)])  # nothing missed, but late too often
    assert not late["ok"]
    m = {"flown_s": 10.0, "realtime": bad, "crashes": []}
    rows = {name: (text, ok) for name, text, ok in runfolder.check(m, Expect())}
    assert rows["realtime"][1] is False and "1.111 % of ticks missed" in rows["realtime"][0]


def test_the_summary_says_when_the_host_fell_behind():
    m = {"flown_s": 10.0, "duration_s": 10.0, "settle_time_s": None, "realtime_factor": 0.9, "links": [],
         "vehicles": 60, "law": "tracking", "mode": "realtime", "steady_error_m": 1.0, "settle_band_m": 0.05,
         "max_tilt_deg": 179.5, "thrust_min_n": 0.0, "thrust_max_n": 40.0, "link_loss_total": 0,
         "control_rate_hz": 90.0, "realtime": runfolder.realtime_health([_sim(900, 20, 44.0, 300.0)]), "crashes": []}
    text = launch.summary(launch.RunResult(out="run", metrics=m, checks=[], returncode=0))
    assert "WARNING: this host could not hold 90 Hz for 60 vehicles: p99 lateness 44.0 ms" in text
    m["realtime"] = runfolder.realtime_health([_sim(900, 0, 1.0, 2.0)])
    assert "WARNING" not in launch.summary(launch.RunResult(out="run", metrics=m, checks=[], returncode=0))


@pytest.mark.flight
def test_a_realtime_flight_reports_its_timing_health(tmp_path):
    res = launch.run(realtime=True, duration_s=2.0, gcs="none", api_port_base=0, out=tmp_path / "run", plots=False)
    assert res.returncode == 0, res.error
    rt = res.metrics["realtime"]
    assert set(rt) >= {"missed_pct", "p99_lateness_ms", "max_lateness_ms", "ok"} and rt["ticks"] >= 3 * 180
    assert any(name == "realtime" for name, _, _ in res.checks)  # --check holds a realtime flight to it
    assert "realtime" not in launch.run(duration_s=1.0, out=tmp_path / "lockstep", plots=False).metrics
