"""Experiments as data: leader paths, shapes in the leader's or the world frame, timed
changes, separation; every validation case, and the reference model on every scenario."""

import itertools
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis import reference
from bridge import trajectory
from controllers import paths, shapes
from controllers.formation import Formation, FormationSpec
from sil import scenario as scenario_mod
from tests.conftest import assert_near_documented, documented_scenario_figures

SCENARIOS = sorted(scenario_mod.SCENARIO_DIR.glob("*.toml"))
START = (0.0, 0.0, 2.0)


def _fd(f, t, h=1e-4):
    return tuple((a - b) / (2 * h) for a, b in zip(f(t + h), f(t - h), strict=True))


PATHS = [
    paths.Circle(START, [0.0, 10.0, 2.0], 10.0, 1.0),
    paths.Circle(START, [0.0, 10.0, 2.0], 10.0, 1.0, clockwise=True),
    paths.Figure8(START, [0.0, 0.0, 2.0], 24.0, 80.0),
    paths.Waypoints(
        START, [[0, 0, 2], [15, 0, 2], [15, 15, 2], [0, 15, 2]], 1.0, loop=True, turn_accel_m_s2=1.4, reach_m=3.0
    ),
    paths.Line(START, 0.7, 30.0, 2.0),
]


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.kind)
@settings(max_examples=60, deadline=None)
@given(t=st.floats(0.5, 70.0))
def test_a_paths_velocity_acceleration_and_yaw_rate_are_its_derivatives(path, t):
    p = path.sample(t)
    assert p.v == pytest.approx(_fd(lambda x: path.sample(x).r, t), abs=2e-3)
    assert p.a == pytest.approx(_fd(lambda x: path.sample(x).v, t), abs=2e-2)
    dyaw = _fd(lambda x: (math.cos(path.sample(x).yaw), math.sin(path.sample(x).yaw)), t)
    assert p.yaw_rate == pytest.approx(-dyaw[0] * math.sin(p.yaw) + dyaw[1] * math.cos(p.yaw), abs=2e-3)
    if np.hypot(p.v[0], p.v[1]) > 1e-6:
        diff = (p.yaw - math.atan2(p.v[1], p.v[0]) + math.pi) % (2 * math.pi) - math.pi
        assert diff == pytest.approx(0.0, abs=1e-9)


def test_the_default_line_is_eq_31_to_the_bit():
    p = paths.Line(START).sample(7.3)
    assert p.r == (0.5 * 7.3, 0.0, 2.0) and p.v == (0.5, 0.0, 0.0) and p.a == (0.0, 0.0, 0.0) and p.yaw == 0.0


def test_waypoint_corners_keep_velocity_continuous_and_within_the_allowance():
    w = PATHS[3]
    prev = w.sample(0.0)
    for k in range(1, 6000):
        p = w.sample(k / 100)
        assert math.dist(p.v, prev.v) < 0.02  # no jump in 10 ms
        assert math.hypot(p.a[0], p.a[1]) <= 1.4 + 1e-6
        prev = p
    # every corner is rounded off near its waypoint, and the legs are flown between them
    near = [min(math.dist(w.sample(k / 20).r[:2], wp[:2]) for k in range(1200)) for wp in w.points]
    assert max(near) < 2.0


def test_a_non_looping_path_stops_at_its_last_point():
    w = paths.Waypoints(START, [[0, 0, 2], [5, 0, 2], [5, 5, 2]], 1.0, turn_accel_m_s2=1.4)
    end = w.sample(1000.0)
    assert end.r == pytest.approx((5.0, 5.0, 2.0)) and end.v == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("shape,n", [(s, n) for s in shapes.SHAPES if s != "custom" for n in (2, 4, 7)])
def test_every_shape_places_every_follower_apart(shape, n):
    slots = shapes.slots(shape, n, 2.6, 1.5)
    assert len(slots) == n and slots[0] == (0.0, 0.0, 0.0)
    assert shapes.closest_pair(slots)[0] > 1.0


def test_the_v_is_the_papers_triangle():
    assert shapes.slots("v", 3, 2.6, 1.5) == ((0.0, 0.0, 0.0), (-2.6, -1.5, 0.0), (-2.6, 1.5, 0.0))


def test_leader_frame_slots_turn_and_their_rates_are_derivatives():
    f = Formation(PATHS[0], FormationSpec(shape="diamond", frame="leader", eta_m=2.0, gamma_m=2.0), 4)
    for t in (3.0, 11.0, 20.0):
        for i in (2, 3, 4):
            o, do, ddo = f.offset(i, f.leader(t), t)
            assert do == pytest.approx(_fd(lambda x, i=i: f.offset(i, f.leader(x), x)[0], t), abs=1e-4)
            assert ddo == pytest.approx(_fd(lambda x, i=i: f.offset(i, f.leader(x), x)[1], t), abs=1e-3)


def test_a_reshape_moves_every_slot_smoothly_to_its_new_place():
    f = Formation(paths.Line(START), FormationSpec(shape="v"), 3)
    f.reshape(10.0, 4.0, FormationSpec(shape="line", gamma_m=2.5))
    assert f.slot(2, 9.99)[0] == (-2.6, -1.5, 0.0) and f.slot(2, 14.0)[0] == (0.0, -2.5, 0.0)
    mid, dmid, _ = f.slot(2, 12.0)
    assert mid == pytest.approx((-1.3, -2.0, 0.0)) and dmid[0] > 0
    assert f.slot(2, 10.0)[1] == (0.0, 0.0, 0.0)  # it starts from rest


def _scenario(**tables):
    return scenario_mod.from_dict(tables)


@pytest.mark.parametrize(
    "tables,words",
    [
        (
            {"formation": {"eta_m": 0.5, "gamma_m": 0.3}, "expect": {"min_separation_m": 1.0}},
            "the slots of vehicles 1 and 2 are 0.58 m apart, closer than [expect] min_separation_m = 1.0 m",
        ),
        ({"formation": {"shape": "custom", "slots_m": [[-2.0, 0.0, 0.0]]}}, "slots_m has 1 slots for 2 followers"),
        ({"formation": {"shape": "custom"}}, "needs slots_m"),
        ({"formation": {"shape": "blob"}}, "shape must be one of v, line, column, diamond, ring, grid, custom"),
        ({"leader": {"path": "circle", "center_m": [0, 0, 2], "radius_m": 0.0}}, "radius_m must be > 0"),
        ({"leader": {"path": "circle", "center_m": [0, 0, 2], "radius_m": -3.0}}, "radius_m must be > 0"),
        ({"leader": {"path": "waypoints", "waypoints_m": [[0, 0, 2]]}}, "waypoints_m needs at least 2 points"),
        ({"leader": {"path": "waypoints", "waypoints_m": [[0, 0, 2], [5, 0, 3]]}}, "share one altitude"),
        (
            {"leader": {"path": "circle", "center_m": [0, 5, 2], "radius_m": 5.0, "speed_m_s": 6.0}},
            "radius_m 5 m at speed_m_s 6 m/s needs 7.20 m/s^2 of turn, more than the airframe's 2.83: fly at most 3.76 m/s",
        ),
        (
            {"leader": {"path": "waypoints", "waypoints_m": [[0, 0, 2], [4, 0, 2], [4, 4, 2]], "speed_m_s": 3.0}},
            "the corner at waypoints_m[1] needs",
        ),
        (
            {"leader": {"path": "figure8", "center_m": [0, 0, 2], "size_m": 20.0, "period_s": 5.0}},
            "a period_s of at least",
        ),
        ({"leader": {"path": "spiral"}}, "path must be one of line, waypoints, circle, figure8"),
        ({"leader": {"path": "circle", "radius_m": 5.0}}, "needs 'center_m'"),
        ({"leader": {"path": "line", "radius_m": 5.0}}, "unknown key 'radius_m' for path = \"line\""),
        (
            {"events": [{"at_s": 5.0, "speed_m_s": 1.0}, {"at_s": 2.0, "speed_m_s": 0.5}]},
            "events[1] at_s = 2 s comes before events[0] at 5 s: events must be in time order",
        ),
        ({"events": [{"at_s": 5.0}]}, "events[0] changes nothing"),
        ({"events": [{"at_s": 5.0, "formation": {"frame": "leader"}}]}, "unknown key 'frame'"),
        (
            {
                "events": [{"at_s": 2.0, "formation": {"eta_m": 0.4, "gamma_m": 0.3}}],
                "expect": {"min_separation_m": 1.0},
            },
            "the formation of events (change 1): the slots of vehicles 1 and 2 are 0.50 m apart",
        ),
        ({"vehicles": 1, "leader": {"speed_m_s": 0.0}, "events": [{"at_s": 1.0, "speed_m_s": 1.0}]}, "is not moving"),
    ],
)
def test_every_validation_case_is_named_before_anything_flies(tables, words):
    with pytest.raises(scenario_mod.ScenarioError) as e:
        _scenario(**tables)
    assert words in str(e.value)


def test_the_legacy_formation_speed_is_the_lines():
    sc = _scenario(formation={"speed_m_s": 0.8, "altitude_m": 3.0})
    assert dict(sc.leader)["speed_m_s"] == 0.8 and sc.formation_model.leader(1.0).r == (0.8, 0.0, 3.0)
    with pytest.raises(scenario_mod.ScenarioError, match="both given"):
        _scenario(formation={"speed_m_s": 0.8}, leader={"speed_m_s": 0.5})


def test_a_resolved_scenario_reads_back_the_same(tmp_path):
    import tomli_w

    sc = scenario_mod.load(scenario_mod.SCENARIO_DIR / "square_reconfigure.toml")
    (tmp_path / "s.toml").write_bytes(tomli_w.dumps(sc.to_dict()).encode())
    again = scenario_mod.load(tmp_path / "s.toml")
    assert again == sc


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_the_reference_model_meets_every_scenarios_expectations(path, tmp_path):
    m = reference.run(tmp_path / "ref", law=None, vehicles=None, scenario=path)
    failed = [c["text"] for c in m["checks"] if not c["ok"]]
    assert m["checks"] and not failed, failed
    documented = documented_scenario_figures().get(path.stem)
    if documented:  # docs/scenarios.md's table quotes this flight's figures
        steady, settle = documented["model"]
        assert_near_documented(steady, m["steady_error_m"], f"{path.stem} model steady error")
        assert_near_documented(settle, m["settle_time_s"], f"{path.stem} model settle time")


def _offsets(traj, follower):
    lead, other = traj["vehicle"] == 1, traj["vehicle"] == follower
    return traj["t_s"][lead], np.column_stack(
        [traj["x_east_m"][other] - traj["x_east_m"][lead], traj["y_north_m"][other] - traj["y_north_m"][lead]]
    )


@pytest.mark.flight
def test_on_the_circle_the_followers_offset_turns_with_the_leader(tmp_path):
    """Half a lap of the 10 m circle at 1 m/s takes pi * 10 s: every follower's offset from
    the leader turns by pi with it, in the SIL (the leader's frame) and not in the world frame."""
    from sil import launch

    path = scenario_mod.SCENARIO_DIR / "diamond_circle.toml"
    res = launch.run(scenario=path, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    t, _ = _offsets(trajectory.read(tmp_path / "run" / "trajectory.csv"), 2)
    k0 = int(np.searchsorted(t, 8.0))
    k1 = int(np.searchsorted(t, 8.0 + math.pi * 10.0))
    for v in (2, 3, 4):
        _, off = _offsets(trajectory.read(tmp_path / "run" / "trajectory.csv"), v)
        a0, a1 = math.atan2(off[k0][1], off[k0][0]), math.atan2(off[k1][1], off[k1][0])
        turned = (a1 - a0) % (2 * math.pi)
        assert turned == pytest.approx(math.pi, abs=0.05), (v, turned)
        assert np.linalg.norm(off[k1]) == pytest.approx(np.linalg.norm(off[k0]), abs=0.05)
    world = tmp_path / "world.toml"
    world.write_text(path.read_text().replace('frame = "leader"', 'frame = "world"'))
    m = reference.run(tmp_path / "ref", law=None, vehicles=None, scenario=world)
    _, off = _offsets(trajectory.read(tmp_path / "ref" / "trajectory.csv"), 2)
    assert math.dist(off[k0], off[k1]) < 0.05 and m["steady_error_m"] < 0.05  # the world frame's does not turn


@pytest.mark.flight
def test_events_are_applied_at_the_same_period_and_recorded(tmp_path):
    from sil import launch

    path = scenario_mod.SCENARIO_DIR / "square_reconfigure.toml"
    res = launch.run(scenario=path, duration_s=32.0, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    (ev,) = [e for e in res.metrics["events"] if e["event"] == "formation"]
    assert ev["t_s"] == 25.0 and ev["period"] == 2250 and ev["transition_s"] == 4.0
    traj = trajectory.read(tmp_path / "run" / "trajectory.csv")
    t, off = _offsets(traj, 2)
    assert np.linalg.norm(off[t >= 31.0][0]) == pytest.approx(2.5, abs=0.1)  # abreast, gamma 2.5 m
    assert np.linalg.norm(off[(t > 20.0) & (t < 24.9)], axis=1) == pytest.approx(math.hypot(2.6, 1.5), abs=0.15)


# --- topologies ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "topology,words",
    [
        ({"kind": "ring"}, "kind must be star, chain, mesh or follows"),
        ({"kind": "star", "follows": [1, 1]}, 'follows = [...] goes with kind = "follows"'),
        ({"follows": [1]}, "follows lists 1 vehicles for the 2 followers"),
        ({"follows": [1, 7]}, "vehicle 3 follows vehicle 7, which is outside the fleet of 3"),
        ({"follows": [2, 1]}, "vehicle 2 follows vehicle 2, which is itself"),
        ({"follows": [3, 2]}, "follows has a cycle: 2 -> 3 -> 2 never reaches the leader"),
    ],
)
def test_a_wrong_topology_is_named(topology, words):
    with pytest.raises(scenario_mod.ScenarioError) as e:
        _scenario(topology=topology)
    assert words in str(e.value)


def test_who_hears_whom():
    chain = _scenario(vehicles=4, topology={"kind": "chain"})
    assert [chain.followed(i) for i in (1, 2, 3, 4)] == [None, 1, 2, 3]
    assert [chain.heard_by(i) for i in (1, 2, 3, 4)] == [(2,), (3,), (4,), ()]
    mesh = _scenario(vehicles=3, topology={"kind": "mesh"})
    assert [mesh.hears(i) for i in (1, 2, 3)] == [(2, 3), (1, 3), (1, 2)] and mesh.followed(3) == 1
    follows = _scenario(vehicles=4, topology={"follows": [1, 2, 2]})
    assert [follows.followed(i) for i in (2, 3, 4)] == [1, 2, 2] and follows.heard_by(2) == (3, 4)


@pytest.mark.flight
def test_along_a_chain_the_error_grows_and_every_link_is_a_real_stream(tmp_path):
    from analysis import chain_study

    r = chain_study.run(tmp_path)
    chain = [v["steady_slot_error_m"] for v in r["topologies"]["chain"]["per_vehicle"]]
    star = [v["steady_slot_error_m"] for v in r["topologies"]["star"]["per_vehicle"]]
    assert all(b > a for a, b in itertools.pairwise(chain[1:]))  # each link passes its vehicle's lag on
    assert chain[-1] > 2.5 * star[-1] and max(star[1:]) - min(star[1:]) < 1e-4
    # docs/scenarios.md's table of the study, to the digits it quotes (mm)
    import re
    from pathlib import Path

    guide = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text()
    for name, measured in (("chain", chain), ("star", star)):
        row = re.search(rf"^\| {name}, steady slot error \|(.*)\|$", guide, re.M).group(1)
        quoted = [float(x) for x in re.findall(r"([\d.]+) mm", row)]
        assert len(quoted) == len(measured) and all(
            abs(q - 1e3 * m) <= 0.005 for q, m in zip(quoted, measured, strict=True)
        ), (name, quoted, [round(1e3 * m, 3) for m in measured])
    import json

    links = {x["link"]: x for x in json.loads((tmp_path / "chain" / "metrics.json").read_text())["links"]}
    for a, b in ((1, 2), (2, 3), (3, 4), (4, 5), (5, 6)):
        name = f"{'leader' if a == 1 else f'vehicle{a}'}->vehicle{b}"
        assert links[name]["sent"] == 1801 and links[name]["delivered"] == 1801 and links[name]["lost"] == 0
    assert "leader->vehicle3" not in links


@pytest.mark.flight
def test_every_topology_flies_the_same_with_and_without_lanes(tmp_path):
    """Lockstep stays deterministic for every topology: lanes (where they apply) change the
    order of work only, leader-link faults on every link included."""
    from sil import launch

    for n, topology in enumerate(({"kind": "chain"}, {"follows": [1, 1, 2]}, {"kind": "mesh"})):
        path = tmp_path / f"t{n}.toml"
        import tomli_w

        path.write_bytes(tomli_w.dumps({"vehicles": 4, "duration_s": 3.0, "topology": topology}).encode())
        kw = dict(scenario=path, link_loss=0.1, link_delay_ms=30.0, link_reorder=0.1, plots=False, rrd=False)
        a = launch.run(out=tmp_path / f"a{n}", **kw)
        b = launch.run(out=tmp_path / f"b{n}", use_lanes=False, **kw)
        assert a.returncode == b.returncode == 0, (a.error, b.error)
        assert (tmp_path / f"a{n}" / "trajectory.csv").read_bytes() == (
            tmp_path / f"b{n}" / "trajectory.csv"
        ).read_bytes()
        links = [x for x in a.metrics["links"] if "sim" not in x["link"]]
        expected = {"chain": 3, "follows": 3, "mesh": 12}[topology.get("kind", "follows")]
        assert len(links) == expected and all(x["sent"] == x["received"] for x in links)
        assert sum(x["injected_loss"] for x in links) > 0  # the fault layer acts on every kind of link


# --- path and speed events ------------------------------------------------------------------


def test_a_path_event_starts_the_new_path_where_the_leader_is_without_a_jump():
    sc = _scenario(
        duration_s=30.0,
        events=[
            {
                "at_s": 10.0,
                "transition_s": 3.0,
                "path": {"path": "circle", "center_m": [5.0, 8.0, 2.0], "radius_m": 8.0, "speed_m_s": 0.5},
            }
        ],
    )
    f = sc.formation_model
    before, at = f.leader(10.0 - 1e-6), f.leader(10.0)
    assert math.dist(before.r, at.r) < 1e-5 and math.dist(before.v, at.v) < 1e-5  # continuous
    for t in (10.5, 11.5, 12.5):  # the blend: velocity is the derivative of position
        p = f.leader(t)
        assert p.v == pytest.approx(_fd(lambda x: f.leader(x).r, t), abs=1e-3)
        assert p.a == pytest.approx(_fd(lambda x: f.leader(x).v, t), abs=1e-2)
    late = f.leader(20.0)
    assert math.dist(late.r[:2], (5.0, 8.0)) == pytest.approx(8.0, abs=1e-9)  # on the new circle
    assert math.hypot(*late.v) == pytest.approx(0.5)


def test_a_speed_event_ramps_the_speed_and_keeps_the_path():
    sc = _scenario(duration_s=30.0, events=[{"at_s": 4.0, "transition_s": 2.0, "speed_m_s": 1.5}])
    f = sc.formation_model
    assert f.leader(3.0).v == (0.5, 0.0, 0.0)
    assert f.leader(5.0).v[0] == pytest.approx(1.0) and f.leader(5.0).a[0] == pytest.approx(0.5)
    assert f.leader(7.0).v[0] == pytest.approx(1.5) and f.leader(7.0).a == (0.0, 0.0, 0.0)
    assert f.leader(7.0).r[0] == pytest.approx(2.0 + (0.5 + 1.5) / 2 * 2.0 + 1.5 * 1.0)  # the ramp, integrated
    assert f.leader(7.0).r[1:] == (0.0, 2.0)


def test_a_faster_speed_that_would_turn_too_hard_is_refused():
    with pytest.raises(scenario_mod.ScenarioError, match=r"events\[0\]: speed_m_s 6 m/s turns at .* try 3\.7"):
        _scenario(
            leader={"path": "circle", "center_m": [0, 5, 2], "radius_m": 5.0, "speed_m_s": 1.0},
            events=[{"at_s": 1.0, "speed_m_s": 6.0}],
        )


@pytest.mark.flight
def test_compare_works_on_any_scenario(tmp_path):
    from analysis import compare

    r = compare.run(tmp_path, scenario=scenario_mod.SCENARIO_DIR / "diamond_circle.toml", law=None)
    assert set(r["max_deviation_m"]) == {"1", "2", "3", "4"} and r["vehicles"] == 4
    assert max(r["max_deviation_m"].values()) < 0.25  # the SIL's drag at 1 m/s, mostly


def test_a_fixed_yaw_is_a_compass_heading():
    north = paths.Line(START, yaw="fixed", yaw_deg=0.0).sample(3.0)
    assert north.yaw == pytest.approx(math.pi / 2) and north.yaw_rate == 0.0  # ENU yaw of north
    assert paths.Circle(START, [0, 10, 2], 10.0, 1.0, yaw="fixed", yaw_deg=90.0).sample(7.0).yaw == pytest.approx(0.0)


# --- two vehicles are never closer than their airframes --------------------------------------

CLOSE_X8S = {"vehicles": 3, "formation": {"shape": "custom", "slots_m": [[-3.0, 0.0, 0.0], [-3.0, 0.3, 0.0]]}}


def test_slots_closer_than_the_airframes_are_refused_by_default_naming_the_pair(tmp_path):
    """Two X8s (0.427 m each: a 0.30 m arm plus a 0.127 m propeller) need 0.85 m between
    their centres; the launcher refuses 0.3 m before anything starts (exit 2)."""
    with pytest.raises(scenario_mod.ScenarioError) as e:
        _scenario(**CLOSE_X8S)
    assert (
        "[formation]: the slots of vehicles 2 and 3 are 0.30 m apart, closer than the 0.85 m their airframes "
        "need (gyro200_x8 0.427 m + gyro200_x8 0.427 m"
    ) in str(e.value)
    bad = tmp_path / "close.toml"
    bad.write_text('vehicles = 3\n[formation]\nshape = "custom"\nslots_m = [[-3.0, 0.0, 0.0], [-3.0, 0.3, 0.0]]\n')
    res = subprocess.run(
        [sys.executable, "-m", "bridge.launch", "--scenario", str(bad), "--out", str(tmp_path / "run")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2 and "vehicles 2 and 3 are 0.30 m apart" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "run").exists()
    # a reshape into touching slots is refused the same way
    with pytest.raises(
        scenario_mod.ScenarioError,
        match=r"the formation of events \(change 1\): the slots of "
        r"vehicles 2 and 3 are 0.30 m apart",
    ):
        _scenario(
            events=[{"at_s": 2.0, "formation": {"shape": "custom", "slots_m": CLOSE_X8S["formation"]["slots_m"]}}],
            vehicles=3,
        )


def test_two_vehicles_that_touch_in_flight_are_a_crash(tmp_path):
    """A stated min_separation_m lets the slots be flown; the flight reports the contact."""
    sc = dict(CLOSE_X8S, duration_s=4.0, expect={"min_separation_m": 0.1})
    path = tmp_path / "touching.toml"
    import tomli_w

    path.write_bytes(tomli_w.dumps(sc).encode())
    m = reference.run(tmp_path / "ref", law=None, vehicles=None, scenario=path)
    contact = [c for c in m["crashes"] if c.get("with")]
    assert [(c["vehicle"], c["with"]) for c in contact] == [(2, 3)]
    assert "touched vehicle 3" in contact[0]["why"] and "0.85 m of their sizes" in contact[0]["why"]
    assert not next(c for c in m["checks"] if c["name"] == "crashes")["ok"]


def test_collisions_are_found_from_the_trajectory_at_the_first_contact():
    from sil import metrics

    t = np.repeat(np.arange(4) * 0.5, 2)
    traj = {
        "t_s": t,
        "vehicle": np.tile([1, 2], 4),
        "x_east_m": np.array([0, 2.0, 0, 1.2, 0, 0.8, 0, 0.5]),
        "y_north_m": np.zeros(8),
        "z_up_m": np.full(8, 2.0),
    }
    (c,) = metrics.collisions(traj, {1: 0.427, 2: 0.384})
    assert (c["t_s"], c["vehicle"], c["with"], c["event"]) == (1.0, 1, 2, "crash")  # 0.8 m < 0.811 m
    assert metrics.collisions(traj, {1: 0.2, 2: 0.2}) == []
