"""Crash detection in every mode: upside down, or into the ground too fast, is an event, a line in
the summary, a STATUSTEXT in the tlog, and a failed check ([expect] crashes_max, 0 by default)."""

import json
import math
import os
import subprocess
import sys

import pytest

from analysis import reference
from bridge.mavlink_io import parser
from bridge.tlog import _records
from controllers.crash import CrashWatch
from sil import launch

LAWS = '''
from controllers.law import PositionLaw, ThrustCommand


class Drop(PositionLaw):
    """No thrust from 0.5 s: a fall from 2 m."""

    def update(self, inp):
        f = self.airframe.mass_kg * self.airframe.g_m_s2 if inp.t < 0.5 else 0.0
        return ThrustCommand(f, (0.0, 0.0, 1.0))


class Flip(PositionLaw):
    """From 0.5 s, a thrust direction below the horizontal: the attitude loop turns it over."""

    def update(self, inp):
        v = (0.0, 0.0, 1.0) if inp.t < 0.5 else (0.0, 0.8, -0.6)  # a roll of 127 deg
        return ThrustCommand(self.airframe.mass_kg * self.airframe.g_m_s2, v)
'''


def _identity():
    return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def test_the_watch_names_the_first_crash_only():
    w = CrashWatch(2)
    assert w.check(1.0, 2.0, (0.0, 0.0, -3.0), _identity()) is None  # falling fast, but in the air
    assert w.check(1.1, 0.2, (0.0, 0.0, -0.6), _identity()) is None  # a landing: slow
    c = math.cos(math.radians(100))
    upside = ((1.0, 0.0, 0.0), (0.0, c, -math.sin(math.radians(100))), (0.0, math.sin(math.radians(100)), c))
    ev = w.check(2.0, 2.0, (0.0, 0.0, 0.0), upside)
    assert ev == {"t_s": 2.0, "event": "crash", "why": "tilt 100 deg, past 90"}
    assert w.check(3.0, 0.1, (0.0, 0.0, -5.0), _identity()) is None  # one crash per vehicle
    ground = CrashWatch(1).check(0.5, 0.25, (0.0, 0.0, -1.5), _identity())
    assert ground["why"] == "hit the ground at 1.50 m/s, faster than 1 m/s"


@pytest.fixture
def laws(tmp_path, monkeypatch):
    (tmp_path / "crashlaws.py").write_text(LAWS)
    monkeypatch.syspath_prepend(str(tmp_path))
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))


def test_the_analytical_model_reports_both_kinds(laws, tmp_path):
    for law, words in (("crashlaws:Drop", "hit the ground"), ("crashlaws:Flip", "tilt")):
        m = reference.run(tmp_path / law.split(":")[1], law=law, vehicles=3, duration_s=4.0)
        assert m["crashes"] and all(words in c["why"] for c in m["crashes"])
        assert {c["vehicle"] for c in m["crashes"]} == {1, 2, 3}
        assert any(c["name"] == "crashes" and not c["ok"] for c in m["checks"])


@pytest.mark.flight
def test_a_crash_in_the_sil_is_an_event_a_summary_line_a_statustext_and_a_failed_check(laws, tmp_path):
    out = tmp_path / "run"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--law",
            "crashlaws:Drop",
            "--duration",
            "4",
            "--no-plots",
            "--no-rrd",
            "--check",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        env=laws,
        timeout=180,
    )
    assert res.returncode == 1, res.stdout + res.stderr  # flown to the end, the check failed
    m = json.loads((out / "metrics.json").read_text())
    assert [c["vehicle"] for c in m["crashes"]] == [1, 2, 3]
    assert all("hit the ground" in c["why"] and 0.5 < c["t_s"] < 1.5 for c in m["crashes"])
    assert "CRASH: vehicle 1 at t =" in res.stdout and "[FAIL] crashes: 3 (<= 0)" in res.stdout
    p = parser()
    texts = [
        msg.text
        for _, pkt in _records(out / "vehicle2.tlog")
        for msg in (p.parse_buffer(pkt) or [])
        if msg.get_type() == "STATUSTEXT"
    ]
    assert any("V2 CRASHED" in t for t in texts), texts
    ok = launch.run(duration_s=4.0, out=tmp_path / "fine", plots=False, rrd=False)
    assert ok.metrics["crashes"] == [] and ("crashes", "0 (<= 0)", True) in ok.checks
