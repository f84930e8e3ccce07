"""Lanes: the plan, the turn, the batch reports (pipes only: no processes, no sockets)."""

import os

import pytest

from bridge import lanes


@pytest.fixture
def plan():
    p = lanes.Lanes(5, cpus=[3, 7], batch=16)
    yield p
    p.close()


def test_vehicles_take_the_lanes_in_turn(plan):
    assert [plan.cpu_of(v) for v in range(1, 6)] == [3, 7, 3, 7, 3]
    assert plan.go(1)["lane_size"] == 3 and plan.go(2)["lane_size"] == 2
    assert plan.go(4)["batch"] == 16 and plan.go(4)["vehicles"] == 5
    assert plan.go(1)["turn"] == plan.go(3)["turn"] != plan.go(2)["turn"]
    # the leader reads the reports, the followers write them
    assert plan.go(1)["reports"] != plan.go(2)["reports"] == plan.go(5)["reports"]


def test_no_more_lanes_than_vehicles():
    p = lanes.Lanes(1, cpus=[0, 1, 2])
    try:
        assert p.cpus == [0] and p.go(1)["lane_size"] == 1
    finally:
        p.close()


@pytest.mark.parametrize(
    "kw,what",
    [({"vehicles": 0}, "vehicle"), ({"vehicles": 2, "batch": 0}, "batch"), ({"vehicles": 2, "cpus": []}, "CPU")],
)
def test_inconsistent_plans_are_refused(kw, what):
    with pytest.raises(ValueError, match=what):
        lanes.Lanes(**kw)


def test_one_turn_per_lane(plan):
    r, w = plan.go(1)["turn"]
    a = lanes.Turn(r, w, timeout_s=0.05, who="vehicle 1")
    b = lanes.Turn(r, w, timeout_s=0.05, who="vehicle 3")
    a.take()
    with pytest.raises(lanes.LaneError, match="vehicle 3: no turn in its lane"):
        b.take()
    a.give()
    b.take()  # now it is b's
    b.give()


def test_the_leader_waits_for_its_slowest_follower(plan):
    leader = lanes.BatchReports(plan.go(1)["reports"], timeout_s=0.05, who="vehicle 1")
    for v, batch in ((2, 0), (3, 0), (2, 1), (4, 0), (5, 0)):
        lanes.BatchReports(plan.go(v)["reports"], timeout_s=0.05, who=f"vehicle {v}").report(v, batch)
    leader.wait([2, 3, 4, 5], 1)
    assert leader.done == {2: 2, 3: 1, 4: 1, 5: 1}
    with pytest.raises(lanes.LaneError, match=r"vehicle 1: vehicle\(s\) \[3, 4, 5\] did not fly batch 1"):
        leader.wait([2, 3, 4, 5], 2)


def test_a_report_to_a_leader_that_has_landed_is_no_error():
    r, w = os.pipe()
    os.close(r)  # the leader's end: it has flown its last batch
    try:
        lanes.BatchReports(w, timeout_s=0.05, who="vehicle 2").report(2, 7)
    finally:
        os.close(w)


def test_the_leader_hears_when_every_follower_is_gone():
    r, w = os.pipe()
    os.close(w)  # the last follower's end
    try:
        with pytest.raises(lanes.LaneError, match="every follower closed"):
            lanes.BatchReports(r, timeout_s=1.0, who="vehicle 1").wait([2], 1)
    finally:
        os.close(r)


def test_a_member_reads_what_the_launcher_wrote(plan):
    leader = lanes.Member.from_go(1, plan.go(1), give_up_s=2.0)
    follower = lanes.Member.from_go(4, plan.go(4), give_up_s=2.0)
    assert leader.followers == [2, 3, 4, 5] and follower.followers == []
    assert leader.batch == follower.batch == 16
    assert leader.turn.timeout_s == 2.0 * 4 and follower.turn.timeout_s == 2.0 * 3  # lane sizes 3 and 2, plus one
    assert (leader.turn.r, leader.turn.w) == tuple(plan.go(3)["turn"])  # vehicles 1 and 3 share a lane
