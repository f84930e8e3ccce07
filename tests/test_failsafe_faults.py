"""Link faults and what a follower does about them: pure logic first, then real flights."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import trajectory
from bridge.faults import LinkFaults, LinkFaultSpec
from bridge.mavlink_io import LeaderSample
from controllers.leader_link import LeaderTracker
from sil import launch
from sil import scenario as scenario_mod


def _sample(t):
    return LeaderSample(int(round(t * 1000)), (0.5 * t, 0.0, 2.0), (0.5, 0.0, 0.0), 1)


# --- the failsafe, as autopilots test their link-loss failsafes: in simulated time --------


def _fly_tracker(tracker, last_sample_t, until_t, rate=90.0):
    """Samples every frame up to last_sample_t, none after; events seen up to until_t."""
    events = []
    for k in range(int(round(until_t * rate)) + 1):
        t = k / rate
        if t <= last_sample_t + 1e-9:
            tracker.offer(_sample(t))
        e = tracker.update(t)
        if e:
            events.append((round(t, 4), e))
    return events


def test_failsafe_does_not_fire_before_the_timeout():
    tr = LeaderTracker(0.5)
    assert _fly_tracker(tr, last_sample_t=2.0, until_t=2.49) == []
    assert not tr.lost


def test_failsafe_fires_after_the_timeout():
    tr = LeaderTracker(0.5)
    events = _fly_tracker(tr, last_sample_t=2.0, until_t=3.0)
    assert len(events) == 1 and events[0][1] == "leader_lost"
    assert 2.5 < events[0][0] <= 2.5 + 1 / 90 + 1e-9
    assert tr.lost


def test_failsafe_recovers_when_fresh_data_returns():
    tr = LeaderTracker(0.5)
    _fly_tracker(tr, last_sample_t=2.0, until_t=3.0)
    tr.offer(_sample(3.0))
    assert tr.update(3.0) == "leader_regained" and not tr.lost
    assert [e["event"] for e in tr.events] == ["leader_lost", "leader_regained"]


def test_disabled_failsafe_takes_no_action():
    for off in (None, 0.0):
        tr = LeaderTracker(off)
        assert _fly_tracker(tr, last_sample_t=1.0, until_t=10.0) == [] and not tr.lost


def test_older_samples_are_ignored_and_counted():
    tr = LeaderTracker(0.5)
    assert tr.offer(_sample(1.0)) and not tr.offer(_sample(0.5)) and not tr.offer(_sample(1.0))
    assert tr.rejected_old == 2 and tr.latest.time_boot_ms == 1000


# --- the fault layer ----------------------------------------------------------------------


def test_fault_layer_is_seeded_and_roughly_as_lossy_as_asked():
    spec = LinkFaultSpec(loss=0.05, delay_ms=20.0, duplicate=0.02, reorder=0.02)
    a, b = LinkFaults(spec, 7, 102, 1 / 90), LinkFaults(spec, 7, 102, 1 / 90)
    fates = [a.fate(k, k / 90) for k in range(20000)]
    assert fates == [b.fate(k, k / 90) for k in range(20000)]
    lost = sum(1 for f in fates if not f) / len(fates)
    assert 0.04 < lost < 0.06
    assert all(d >= 0.020 for f in fates for d in f)
    assert any(len(f) == 2 for f in fates) and a.delivery_frame(10, 0.020) == 12
    other = LinkFaults(spec, 8, 102, 1 / 90)
    assert [other.fate(k, k / 90) for k in range(2000)] != fates[:2000]  # another seed, other draws


def test_outages_drop_everything_inside_the_window():
    f = LinkFaults(LinkFaultSpec(outages_s=((1.0, 2.0),)), 0, 1, 1 / 90)
    assert f.fate(89, 0.99) == (0.0,) and f.fate(90, 1.0) == () and f.fate(179, 1.99) == ()
    assert f.fate(180, 2.0) == (0.0,)


@pytest.mark.parametrize("bad", [{"loss": -0.1}, {"duplicate": 1.5}, {"delay_ms": -1.0}, {"outages_s": ((2.0, 1.0),)}])
def test_bad_fault_specs_are_named(bad):
    with pytest.raises(ValueError, match=next(iter(bad)).split("_s")[0]):
        LinkFaultSpec(**bad)


@settings(max_examples=200, deadline=None)
@given(
    st.recursive(
        st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
        lambda c: (
            st.lists(c, max_size=3)
            | st.dictionaries(
                st.sampled_from(
                    [
                        "name",
                        "vehicles",
                        "law",
                        "formation",
                        "links",
                        "leader",
                        "loss",
                        "wind",
                        "speed_m_s",
                        "expect",
                        "initial",
                        "positions_m",
                        "junk",
                    ]
                ),
                c,
                max_size=4,
            )
        ),
        max_leaves=12,
    )
)
def test_scenario_validation_only_ever_raises_scenario_errors(d):
    if not isinstance(d, dict):
        d = {"name": d}
    try:
        scenario_mod.from_dict(d)
    except scenario_mod.ScenarioError:
        pass


# --- real flights through the launcher -----------------------------------------------------


def _scenario(tmp_path, links: str, duration=12.0) -> str:
    path = tmp_path / "faulty.toml"
    path.write_text(f'name = "faulty"\nduration_s = {duration}\n{links}')
    return str(path)


@pytest.mark.flight
def test_leader_outage_longer_than_the_timeout_fires_holds_and_rejoins(tmp_path):
    sc = _scenario(tmp_path, "[links]\nleader_timeout_s = 0.5\n[links.leader]\noutages_s = [[6.0, 8.0]]\n")
    res = launch.run(scenario=sc, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    events = res.metrics["events"]
    for v in (2, 3):
        mine = [e for e in events if e["vehicle"] == v]
        assert [e["event"] for e in mine] == ["leader_lost", "leader_regained"], events
        assert 6.49 < mine[0]["t_s"] < 6.52  # last sample at 5.989 s + 0.5 s
        assert 8.0 <= mine[1]["t_s"] < 8.02
    traj = trajectory.read(res.out / "trajectory.csv")
    # while the leader is lost the command is frozen at the last slot; the follower, which
    # was flying at 0.5 m/s, stops on it while the leader flies on
    held = (traj["vehicle"] == 2) & (traj["t_s"] > 6.52) & (traj["t_s"] < 7.99)
    leader = (traj["vehicle"] == 1) & (traj["t_s"] > 6.52) & (traj["t_s"] < 7.99)
    for axis in ("xd_east_m", "yd_north_m", "zd_up_m"):
        assert np.ptp(traj[axis][held]) == 0.0
    assert abs(traj["x_east_m"][held][-1] - traj["xd_east_m"][held][-1]) < 0.02
    assert np.ptp(traj["x_east_m"][leader]) > 0.6
    assert res.metrics["settle_time_s"] is not None  # and rejoined
    dump = (res.out / "flight.tlog").read_bytes()
    assert b"leader lost" in dump and b"rejoining" in dump  # STATUSTEXT to the ground station


@pytest.mark.flight
def test_leader_outage_shorter_than_the_timeout_does_nothing(tmp_path):
    sc = _scenario(tmp_path, "[links]\nleader_timeout_s = 0.5\n[links.leader]\noutages_s = [[6.0, 6.4]]\n")
    res = launch.run(scenario=sc, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0 and res.metrics["events"] == []


@pytest.mark.flight
def test_disabled_failsafe_takes_no_action_in_flight(tmp_path):
    sc = _scenario(tmp_path, "[links]\nleader_timeout_s = 0\n[links.leader]\noutages_s = [[6.0, 8.0]]\n")
    res = launch.run(scenario=sc, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0 and res.metrics["events"] == []


@pytest.mark.flight
def test_formation_converges_under_5_percent_loss_and_20_ms_delay(tmp_path):
    res = launch.run(link_loss=0.05, link_delay_ms=20.0, out=tmp_path / "a", plots=False, rrd=False)
    assert res.returncode == 0
    assert res.metrics["steady_error_m"] < 0.02 and res.metrics["settle_time_s"] < 5.0
    # docs/robustness.md's figures: "settles in 2.57 s to 0.0057 m, as on a clean link"
    import re
    from pathlib import Path

    guide = (Path(__file__).resolve().parents[1] / "docs" / "robustness.md").read_text()
    settle, steady = re.search(r"the triangle settles in ([\d.]+) s to ([\d.]+) m", guide).groups()
    assert abs(res.metrics["settle_time_s"] - float(settle)) <= 0.005
    assert abs(res.metrics["steady_error_m"] - float(steady)) <= 0.00005
    injected = [link["injected_loss"] for link in res.metrics["links"] if link["link"].startswith("leader")]
    assert all(60 < n < 120 for n in injected)  # about 5 % of 1801 on each leader link
    again = launch.run(link_loss=0.05, link_delay_ms=20.0, out=tmp_path / "b", plots=False, rrd=False)
    assert (res.out / "trajectory.csv").read_bytes() == (again.out / "trajectory.csv").read_bytes()


@pytest.mark.flight
def test_sim_link_loss_and_duplicates_cost_retries_not_trajectory(tmp_path):
    clean = launch.run(duration_s=6.0, out=tmp_path / "clean", plots=False, rrd=False)
    sc = _scenario(tmp_path, "[links.sim]\nloss = 0.05\nduplicate = 0.05\n", duration=6.0)
    faulty = launch.run(scenario=sc, out=tmp_path / "faulty", plots=False, rrd=False)
    assert faulty.returncode == 0, faulty.error
    assert (clean.out / "trajectory.csv").read_bytes() == (faulty.out / "trajectory.csv").read_bytes()
    reports = [json.loads((faulty.out / f"vehicle{i}.json").read_text()) for i in (1, 2, 3)]
    assert all(r["links"]["sim"]["retries"] > 0 for r in reports)
