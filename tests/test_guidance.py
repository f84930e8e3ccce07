"""Commanded flight as pure code: moves, modes, missions, offboard, landing, and scenario commands."""

import math

import pytest

from controllers import guidance as G
from controllers.law import ZERO, Reference
from controllers.moves import Move
from sil import scenario as scenario_mod

HOME = (0.0, 0.0, 2.0)
DT = 1.0 / 90.0


def test_a_move_starts_where_the_reference_is_and_ends_at_rest_within_its_limits():
    v0, a0 = (0.5, 0.0, 0.0), (0.0, 0.1, 0.0)
    m = Move(3.0, (1.0, 2.0, 2.0), v0, a0, (1.0, 22.0, 2.0), speed_m_s=2.0, accel_m_s2=1.0)
    r = m.sample(3.0)
    assert r.r == pytest.approx((1.0, 2.0, 2.0)) and r.v == pytest.approx(v0) and r.a == pytest.approx(a0)
    end = m.sample(m.end_s)
    assert end.r == (1.0, 22.0, 2.0) and end.v is ZERO and end.a is ZERO
    samples = [m.sample(3.0 + k * 0.01) for k in range(int((m.end_s - 3.0) / 0.01))]
    assert max(math.hypot(*s.v) for s in samples) <= 2.0 * 1.05
    assert max(math.hypot(*s.a) for s in samples) <= 1.0 * 1.05
    assert m.sample(m.end_s - 1e-9).r == pytest.approx(end.r, abs=1e-6)  # continuous at its end


def _fly(g, t0, t1, formation_ref=None, r=None):
    """Step guidance from t0 to t1 with the vehicle exactly on its reference."""
    ref = None
    t = t0
    while t < t1 - 1e-12:
        here = (g.last.r if g.last is not None else HOME) if r is None else r
        ref = g.reference(t, here, g.last.v if g.last is not None else ZERO, formation_ref or Reference(HOME))
        t += DT
    return ref


def test_goto_then_hold_then_back_to_the_formation_continuously():
    g = G.Guidance(1, G.Settings(), HOME)
    f_ref = Reference((0.0, 0.0, 2.0))
    assert g.reference(0.0, HOME, ZERO, f_ref) is f_ref  # formation: the formation's own reference
    assert g.apply(1.0, G.Goto((0.0, 10.0, 2.0))).startswith("goto 10.0 m")
    assert g.mode == "goto" and [n.value for n in g.notices] == ["goto"]
    ref = _fly(g, 1.0, 20.0, f_ref)
    assert ref.r == (0.0, 10.0, 2.0)
    g.apply(20.0, G.SetMode("hold"))
    assert g.mode == "hold" and _fly(g, 20.0, 22.0, f_ref).r == pytest.approx((0.0, 10.0, 2.0))
    g.apply(22.0, G.SetMode("formation"))
    first = g.reference(22.0, g.last.r, ZERO, f_ref)
    assert first.r == pytest.approx((0.0, 10.0, 2.0))  # the blend starts where the reference was
    assert _fly(g, 22.0, 40.0, f_ref) is f_ref  # and ends on the formation's
    assert [e["mode"] for e in g.events] == ["goto", "hold", "formation"]


@pytest.mark.parametrize(
    "target, why",
    [
        ((0.0, 600.0, 2.0), "farther than max_goto_m = 500 m"),
        ((math.nan, 0.0, 2.0), "not finite"),
        ((0.0, 10.0, -1.0), "below the ground"),
    ],
)
def test_a_goto_the_vehicle_must_not_fly_is_refused_with_the_reason(target, why):
    g = G.Guidance(1, G.Settings(), HOME)
    with pytest.raises(G.CommandRefused, match=why):
        g.apply(0.0, G.Goto(target))
    assert g.mode == "formation" and not g.notices


def test_a_mission_is_flown_item_by_item_then_holds():
    g = G.Guidance(1, G.Settings(cruise_m_s=4.0, accel_m_s2=2.0), HOME)
    items = (
        G.MissionItem((5.0, 0.0, 2.0), hold_s=1.0),
        G.MissionItem((5.0, 5.0, 2.0)),
        G.MissionItem((0.0, 5.0, 3.0), speed_m_s=1.0),
    )
    with pytest.raises(G.CommandRefused, match="no mission"):
        g.apply(0.0, G.StartMission())
    g.apply(0.0, G.SetMission(items))
    g.apply(0.0, G.StartMission())
    _fly(g, 0.0, 60.0)
    reached = [e for e in g.events if e["event"] == "mission_item_reached"]
    assert [e["seq"] for e in reached] == [0, 1, 2]
    assert reached[1]["t_s"] - reached[0]["t_s"] > 1.0  # it waited its hold time at the first
    assert g.mode == "hold" and g.last.r == (0.0, 5.0, 3.0) and g.cruise == 1.0
    with pytest.raises(G.CommandRefused, match="farther than"):
        g.apply(60.0, G.SetMission((G.MissionItem((900.0, 0.0, 2.0)),)))
    assert len(g.mission) == 3  # a refused upload leaves the mission as it was


def test_offboard_needs_setpoints_and_holds_when_they_stop():
    g = G.Guidance(2, G.Settings(), HOME)
    with pytest.raises(G.CommandRefused, match="no offboard setpoint"):
        g.apply(0.0, G.SetMode("offboard"))
    g.apply(0.0, G.Setpoint(r=(1.0, 1.0, 2.5)))
    g.apply(0.0, G.SetMode("offboard"))
    assert g.reference(0.1, HOME, ZERO, None).r == (1.0, 1.0, 2.5)
    g.apply(0.2, G.Setpoint(v=(1.0, 0.0, 0.0)))  # velocity only: the reference moves at it
    a = g.reference(0.3, HOME, ZERO, None).r
    b = g.reference(0.4, HOME, ZERO, None).r
    assert b[0] - a[0] == pytest.approx(0.1)
    g.reference(0.8, HOME, ZERO, None)  # 0.6 s after the last setpoint
    assert g.mode == "hold"
    assert any(n.kind == "text" and "offboard setpoints stopped" in n.value for n in g.notices)
    assert any(e["event"] == "offboard_timeout" for e in g.events)
    with pytest.raises(G.CommandRefused, match="not finite"):
        g.apply(1.0, G.Setpoint(r=(math.inf, 0.0, 1.0)))


def test_land_descends_and_disarms_on_the_ground():
    g = G.Guidance(1, G.Settings(), HOME)
    g.reference(0.0, HOME, ZERO, Reference(HOME))
    with pytest.raises(G.CommandRefused, match="in the air"):
        g.apply(0.0, G.Arm(False))
    g.apply(0.0, G.Land())
    t, z = 0.0, 2.0
    while g.armed and t < 30.0:
        ref = g.reference(t, (0.0, 0.0, max(z, 0.1)), (0.0, 0.0, 0.0), None)
        z = ref.r[2]
        t += DT
    assert not g.armed and g.mode == "land" and t < 10.0
    with pytest.raises(G.CommandRefused, match="disarmed"):
        g.apply(t, G.Goto((0.0, 1.0, 2.0)))
    g.apply(t, G.Arm(True))
    assert g.armed and g.mode == "hold"


def test_a_change_of_speed_retimes_the_move_under_way():
    g = G.Guidance(1, G.Settings(), HOME)
    g.apply(0.0, G.Goto((0.0, 40.0, 2.0)))
    slow_end = g._traj.end_s
    _fly(g, 0.0, 2.0)
    g.apply(2.0, G.SetSpeed(6.0))
    assert g._traj.end_s < slow_end and g._traj.p1 == (0.0, 40.0, 2.0)
    with pytest.raises(G.CommandRefused, match="speed must be in"):
        g.apply(2.0, G.SetSpeed(0.0))


def _scenario(events: str, extra: str = ""):
    import tomllib

    return scenario_mod.from_dict(tomllib.loads(extra + events), "test.toml")


def test_scenario_events_carry_commands_missions_and_parameters():
    sc = _scenario("""
[[events]]
at_s = 2
command = "goto"
to_m = [0.0, 10.0, 2.0]
speed_m_s = 3.0
[[events]]
at_s = 4
mission = [[0.0, 0.0, 2.0], [5.0, 0.0, 2.0]]
[[events]]
at_s = 5
param = { POS_K1 = 3.0 }
[[events]]
at_s = 6
command = "formation"
vehicle = 2
""")
    one = sc.commands_for(1)
    assert [type(c).__name__ for _, c in one] == ["Goto", "SetMission", "StartMission", "SetParam"]
    assert one[0][1].r == (0.0, 10.0, 2.0) and one[0][1].speed_m_s == 3.0
    two = sc.commands_for(2)
    assert [type(c).__name__ for _, c in two] == ["SetParam", "SetMode"]
    d = sc.to_dict()  # a run folder's resolved scenario keeps them
    assert scenario_mod.from_dict(d, "again").commands_for(1) == one


@pytest.mark.parametrize(
    "event, message",
    [
        ('command = "fly"', "command must be one of goto"),
        ('command = "goto"', "needs to_m"),
        ('command = "goto"\nto_m = [0, 900, 2]', "farther than max_goto_m = 500 m"),
        ('command = "hold"\nto_m = [0, 1, 2]', "takes no to_m"),
        ("param = 3", "param must be a table"),
        ('command = "hold"\nvehicle = 7', "for vehicle 7, but the fleet has 3"),
        ("mission = [[0, 1]]", r"mission\[0\] must be \[x, y, z\]"),
    ],
)
def test_bad_scenario_commands_are_named_before_anything_flies(event, message):
    with pytest.raises(scenario_mod.ScenarioError, match=message):
        _scenario(f"[[events]]\nat_s = 1\n{event}\n")


def test_max_goto_m_is_a_scenario_field():
    sc = _scenario('[[events]]\nat_s = 1\ncommand = "goto"\nto_m = [0, 900, 2]\n', "[guidance]\nmax_goto_m = 1000\n")
    assert sc.guidance.max_goto_m == 1000.0
