"""Honest realtime: whether the host held the control rate, from the sim nodes' own tick reports.

No clock here: the reports are made up, or come from a flight whose timing is not judged.
"""

import json
import subprocess
import sys

import pytest

from bridge import overrun
from sil import launch, runfolder
from sil import scenario as scenario_mod
from sil.scenario import Expect
from tests.conftest import summary_of


def _sim(ticks, missed, p99, worst):
    return {"ticks": ticks, "missed_deadlines": missed, "tick_lateness_ms": {"p50": 0.1, "p99": p99, "max": worst}}


def test_a_host_that_keeps_up_is_ok_and_one_that_does_not_is_named():
    good = runfolder.realtime_health([_sim(900, 0, 1.2, 4.0), _sim(900, 0, 1.5, 6.0)])
    assert (
        good["ok"] and good["missed_pct"] == 0.0 and good["p99_lateness_ms"] == 1.5 and good["max_lateness_ms"] == 6.0
    )
    bad = runfolder.realtime_health([_sim(900, 0, 1.2, 4.0), _sim(900, 20, 44.0, 300.0)])
    assert not bad["ok"] and bad["missed_pct"] == pytest.approx(100 * 20 / 1800) and bad["p99_lateness_ms"] == 44.0
    late = runfolder.realtime_health([_sim(900, 0, 7.0, 9.0)])  # nothing missed, but late too often
    assert not late["ok"]
    m = {"flown_s": 10.0, "realtime": bad, "crashes": []}
    rows = {name: (text, ok) for name, text, ok in runfolder.check(m, Expect())}
    assert rows["realtime"][1] is False and "1.111 % of ticks missed" in rows["realtime"][0]


def test_the_summary_says_when_the_host_fell_behind():
    m = {
        "flown_s": 10.0,
        "duration_s": 10.0,
        "settle_time_s": None,
        "realtime_factor": 0.9,
        "vehicles": 60,
        "mode": "realtime",
        "steady_error_m": 1.0,
        "max_tilt_deg": 179.5,
        "realtime": runfolder.realtime_health([_sim(900, 20, 44.0, 300.0)]),
    }
    text = summary_of(m)
    assert "WARNING: this host could not hold 90 Hz for 60 vehicles: p99 lateness 44.0 ms" in text
    m["realtime"] = runfolder.realtime_health([_sim(900, 0, 1.0, 2.0)])
    assert "WARNING" not in summary_of(m)


@pytest.mark.flight
def test_a_realtime_flight_reports_its_timing_health(tmp_path):
    res = launch.run(
        realtime=True, duration_s=2.0, gcs="none", api_port_base=0, out=tmp_path / "run", plots=False, rrd=False
    )
    assert res.returncode == 0, res.error
    rt = res.metrics["realtime"]
    assert set(rt) >= {"missed_pct", "p99_lateness_ms", "max_lateness_ms", "ok"} and rt["ticks"] >= 3 * 180
    assert any(name == "realtime" for name, _, _ in res.checks)  # --check holds a realtime flight to it
    assert "realtime" not in launch.run(duration_s=1.0, out=tmp_path / "lockstep", plots=False, rrd=False).metrics


def test_the_watch_tells_a_passing_stall_from_a_sustained_overrun():
    w = overrun.OverrunWatch(vehicles=2, control_rate_hz=90.0, missed_pct_max=0.1, late_ms_max=5.0)
    n = overrun.REPORT_EVERY
    w.report(1, n, 0, 0.8)
    w.report(2, n, 0, 1.2)
    assert not w.behind and not w.sustained
    w.report(1, 2 * n, 9, 40.0)  # a stall: 9 of 45 ticks missed in one window
    assert (
        w.behind
        and not w.sustained
        and w.text() == ("this host is not holding 90 Hz for 2 vehicles: 6.67 % of ticks missed, up to 40 ms late")
    )
    w.report(1, 3 * n, 9, 0.5)  # it passed
    w.report(1, 3 * n, 9, 0.5)  # a repeated report changes nothing
    w.report(1, 4 * n, 20, 30.0)
    assert not w.sustained
    w.report(1, 5 * n, 31, 30.0)  # two windows in a row past 10 %: sustained
    assert w.sustained and w.first_sustained == {"t_s": 2.5, "vehicle": 1, "window_missed_pct": 24.444}
    assert "stopped at t = 2.50 s (--on-overrun stop): this host cannot hold 90 Hz for 2 vehicles" in w.stop_text()
    w.report(2, 2 * n, 45, 500.0)
    assert w.first_sustained["vehicle"] == 1  # the first one is kept


@pytest.mark.flight
def test_on_overrun_stop_ends_a_flight_that_cannot_keep_up_cleanly(tmp_path):
    # 20 ms of extra work per 11.1 ms tick: no host keeps 90 Hz, and a stall only makes it later
    res = launch.run(
        realtime=True,
        duration_s=60.0,
        gcs="none",
        api_port_base=0,
        out=tmp_path / "run",
        plots=False,
        rrd=False,
        tick_load_ms=20.0,
        on_overrun="stop",
    )
    assert res.returncode == 1 and "(--on-overrun stop): this host cannot hold 90 Hz for 3 vehicles" in res.error
    m = res.metrics
    assert m["error"] == res.error and 0.0 < m["flown_s"] < 30.0
    rt = m["realtime"]
    assert not rt["ok"] and rt["on_overrun"] == "stop" and rt["sustained_overrun"]["window_missed_pct"] > 10.0
    assert rt["sustained_overrun"]["t_s"] <= m["flown_s"] + 1.0
    rows = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()
    assert len(rows) > 3 * 45  # readable up to the stop
    assert any(name == "realtime" and not ok for name, _, ok in res.checks)


@pytest.mark.flight
def test_the_launcher_warns_while_it_flies_and_flies_on_by_default(tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--realtime",
            "--duration",
            "2",
            "--gcs",
            "none",
            "--api-port-base",
            "0",
            "--no-plots",
            "--no-rrd",
            "--tick-load-ms",
            "20",
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert res.returncode == 0, res.stdout + res.stderr  # warned, not stopped, and no --check
    assert "WARNING: this host is not holding 90 Hz for 3 vehicles" in res.stderr
    assert "flew 2.00 of 2.0 s" in res.stdout and "WARNING: this host could not hold 90 Hz" in res.stdout
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["realtime"]["sustained_overrun"] is not None and m["realtime"]["on_overrun"] == "warn"


def test_realtime_options_on_a_lockstep_flight_are_named_before_anything_starts(tmp_path):
    for kw in ({"tick_load_ms": 20.0}, {"on_overrun": "stop"}):
        with pytest.raises(scenario_mod.ScenarioError, match="for realtime flights"):
            launch.run(out=tmp_path / "run", plots=False, rrd=False, **kw)
    with pytest.raises(scenario_mod.ScenarioError, match="--on-overrun must be warn or stop"):
        launch.run(realtime=True, out=tmp_path / "run", plots=False, rrd=False, on_overrun="panic")
    assert not (tmp_path / "run").exists()
