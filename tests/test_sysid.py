"""Identification of Table 1 through the SIL (analysis/sysid.py)."""

import json

import pytest

from analysis import sysid

pytestmark = pytest.mark.flight


@pytest.fixture(scope="module")
def data():
    """One identification flight over UDP (a real sim node), reused by the tests below."""
    return sysid.fly(seed=1)


def test_every_estimate_within_2_percent_of_table1(data):
    est = sysid.estimate(data)
    for key, value in sysid.TABLE1.items():
        assert est[key] == pytest.approx(value, rel=0.02), key
    assert est["motor_tau_s"] == pytest.approx(0.020, rel=0.10)  # the model's 20 ms lag, found from data


def test_ignoring_the_motor_lag_biases_the_inertias(data, monkeypatch):
    # With the lag forced to (almost) nothing and no delay, the same data give estimates
    # off by more than the 2 % the full model achieves.
    monkeypatch.setattr(sysid, "_golden", lambda f, a, b, tol=1e-6: 1e-4 if a > 0 else 0.0)
    est = sysid.estimate(data)
    worst = max(abs(est[k] - v) / v for k, v in sysid.TABLE1.items())
    assert worst > 0.05


def test_cli_writes_the_table(tmp_path, capsys):
    assert sysid.main(["--json", str(tmp_path / "sysid.json")]) == 0
    out = json.loads((tmp_path / "sysid.json").read_text())
    assert set(out) >= {"kf", "ktau", "I1", "I2", "I3"}
    assert out["kf"]["table1"] == 28.0269 and out["kf"]["declared"] == 28.0269 and out["airframe"] == "gyro200_x8"
    assert all(abs(out[k]["rel_error"]) < 0.02 for k in sysid.TABLE1)
    assert "Table 1" in capsys.readouterr().out
