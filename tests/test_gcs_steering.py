"""Steering a vehicle through its ground-station link, message by message, as pymavlink encodes them.

No sockets: each test hands the link what a client sends and reads what it answers
(MAVSDK and MAVProxy fly the same protocol over UDP in tests/test_mavsdk.py and
tests/test_mavproxy.py).
"""

import math

import pytest
from pymavlink import mavutil

from aircraft import model as aircraft_model
from bridge import mavlink_io
from bridge.mavlink_io import mavlink2 as M
from bridge.xplane import SimState
from controllers import guidance, paths
from tests.test_gcs import make_link

DEG_PER_M = 180.0 / (aircraft_model.load("gyro200_x8").world.radius_m * math.pi)  # the simulated planet


def _gcs():
    return M.MAVLink(None, srcSystem=255, srcComponent=190)


def _decode(packets):
    p = mavlink_io.parser()
    return [m for pkt in packets for m in p.parse_buffer(pkt) or []]


def _state(t=1.0, r=(0.0, 0.0, 2.0)):
    return SimState(
        t,
        r,
        (0.0, 0.0, 0.0),
        (0.0, 0.0, math.radians(90)),
        (0.0, 0.0, 0.0),
        (math.radians(-23.2102), math.radians(-45.8757), r[2]),
        (0.1,) * 8,
    )


def _send(link, msg, g=None):
    g = g or _gcs()
    return _decode(link.handle(_decode([msg.pack(g)])[0]))


def _long(link, command, *params, confirmation=0, target=None):
    g = _gcs()
    p = list(params) + [0.0] * (7 - len(params))
    return _send(link, g.command_long_encode(target or link.mav.srcSystem, 1, command, confirmation, *p), g)


def _int(link, command, frame, p1, p2, p3, p4, x, y, z):
    g = _gcs()
    return _send(link, g.command_int_encode(link.mav.srcSystem, 1, frame, command, 0, 0, p1, p2, p3, p4, x, y, z), g)


def _flying(vehicle=1):
    link = make_link(vehicle)
    s = _state()
    link.telemetry(0, s, 0.0)
    link.step.guidance.reference(0.0, s.r, s.v, link.step.formation.reference(1, 0.0) if vehicle == 1 else None)
    return link


def _ack(replies):
    acks = [m for m in replies if m.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1, replies  # exactly one
    return acks[0]


def _texts(replies):
    """The STATUSTEXTs' texts, chunks joined."""
    texts = []
    for m in replies:
        if m.get_type() == "STATUSTEXT":
            if m.id and m.chunk_seq > 0:
                texts[-1] += m.text
            else:
                texts.append(m.text)
    return " | ".join(texts)


def test_heartbeat_carries_the_mode_as_px4_so_pymavlink_names_it():
    link = _flying()
    hb = next(m for m in _decode(link.telemetry(90, _state(), 1.0)) if m.get_type() == "HEARTBEAT")
    assert hb.autopilot == M.MAV_AUTOPILOT_PX4 and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert mavutil.mode_string_v10(hb) == "FOLLOWME"  # formation
    for name, mode in (("LOITER", "hold"), ("POSCTL", "goto"), ("LAND", "land")):
        base, main, sub = mavutil.px4_map[name]
        ack = _ack(_long(link, M.MAV_CMD_DO_SET_MODE, base, main, sub))
        assert ack.result == M.MAV_RESULT_ACCEPTED and link.step.guidance.mode == mode
        out = _decode(link.telemetry(91, _state(), 1.0))  # the change is announced at once
        hb = next(m for m in out if m.get_type() == "HEARTBEAT")
        assert mavutil.mode_string_v10(hb) == name and f"mode {mode}" in _texts(out)


def test_a_mode_that_is_not_ours_is_denied_with_the_reason():
    link = _flying()
    replies = _long(link, M.MAV_CMD_DO_SET_MODE, *mavutil.px4_map["RTL"])
    assert _ack(replies).result == M.MAV_RESULT_DENIED and "none of this vehicle's" in _texts(replies)
    assert _ack(_long(link, M.MAV_CMD_DO_SET_MODE, math.nan, 4, 3)).result == M.MAV_RESULT_DENIED
    assert link.step.guidance.mode == "formation"


def test_reposition_moves_the_target_and_refuses_what_is_too_far():
    link = _flying()
    lat, lon = int(round(-23.2102e7)), int(round(-45.8757e7))
    north = lat + int(round(20 * DEG_PER_M * 1e7))
    ack = _ack(_int(link, M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL, -1, 1, 0, math.nan, north, lon, 2.0))
    assert ack.result == M.MAV_RESULT_ACCEPTED and ack.command == M.MAV_CMD_DO_REPOSITION
    g = link.step.guidance
    assert g.mode == "goto" and g._traj.p1 == pytest.approx((0.0, 20.0, 2.0), abs=0.02)
    far = lat + int(round(600 * DEG_PER_M * 1e7))
    replies = _int(link, M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL, -1, 1, 0, math.nan, far, lon, 2.0)
    assert _ack(replies).result == M.MAV_RESULT_DENIED and "max_goto_m = 500 m" in _texts(replies)
    assert g._traj.p1 == pytest.approx((0.0, 20.0, 2.0), abs=0.02)  # the refused one changed nothing
    replies = _int(link, M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_LOCAL_NED, -1, 1, 0, 0, 0, 0, 0)
    assert _ack(replies).result == M.MAV_RESULT_DENIED and "frame" in _texts(replies)
    # COMMAND_LONG in degrees; NaN latitude and longitude: here, at a new altitude
    ack = _ack(_long(link, M.MAV_CMD_DO_REPOSITION, 2.0, 1, 0, 90.0, math.nan, math.nan, 5.0))
    assert ack.result == M.MAV_RESULT_ACCEPTED and g._traj.p1[2] == pytest.approx(5.0, abs=0.01)
    assert g._traj.yaw == pytest.approx(0.0, abs=1e-9) and g.cruise == 2.0  # heading 90 deg: east


def test_a_retransmitted_command_is_acknowledged_again_but_done_once():
    link = _flying()
    link.step.command(0.0, guidance.SetMission((guidance.MissionItem((0.0, 5.0, 2.0)),)))
    first = _ack(_long(link, M.MAV_CMD_MISSION_START, 0, 0, confirmation=0))
    assert first.result == M.MAV_RESULT_ACCEPTED
    starts = sum(1 for e in link.step.events if e.get("command") == "StartMission")
    again = _ack(_long(link, M.MAV_CMD_MISSION_START, 0, 0, confirmation=1))
    assert again.result == M.MAV_RESULT_ACCEPTED
    assert sum(1 for e in link.step.events if e.get("command") == "StartMission") == starts  # not twice


def test_change_speed_land_and_arming():
    leader, follower = _flying(1), _flying(2)
    assert _ack(_long(leader, M.MAV_CMD_DO_CHANGE_SPEED, 1, 1.0, -1)).result == M.MAV_RESULT_ACCEPTED
    assert leader.step.formation.path.ratio == pytest.approx(2.0)  # the leader's path: 0.5 -> 1.0 m/s
    replies = _long(follower, M.MAV_CMD_DO_CHANGE_SPEED, 1, 1.0, -1)
    assert _ack(replies).result == M.MAV_RESULT_DENIED and "command the leader" in _texts(replies)
    assert _ack(_long(leader, M.MAV_CMD_DO_CHANGE_SPEED, 1, math.nan, -1)).result == M.MAV_RESULT_DENIED
    assert _ack(_long(leader, M.MAV_CMD_COMPONENT_ARM_DISARM, 0)).result == M.MAV_RESULT_DENIED  # in the air
    assert _ack(_long(leader, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == M.MAV_RESULT_ACCEPTED  # armed already
    assert (
        _ack(_long(leader, M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, 0)).result
        == M.MAV_RESULT_ACCEPTED
    )
    assert leader.step.guidance.mode == "land"
    assert _ack(_long(leader, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, -23.0, -45.0, 0)).result == M.MAV_RESULT_DENIED
    assert _ack(_long(leader, M.MAV_CMD_NAV_LOITER_UNLIM)).result == M.MAV_RESULT_ACCEPTED
    assert leader.step.guidance.mode == "hold"


def test_change_speed_means_what_mavlink_says_in_formation():
    """param2: a speed in m/s; -1 no change; -2 the default, the scenario's path speed (0.5 m/s)."""
    leader = _flying(1)

    def path_speed():
        return paths.nominal_speed(leader.step.formation.path)

    assert _ack(_long(leader, M.MAV_CMD_DO_CHANGE_SPEED, 1, -1, -1)).result == M.MAV_RESULT_ACCEPTED
    assert path_speed() == pytest.approx(0.5)  # no change
    assert _ack(_long(leader, M.MAV_CMD_DO_CHANGE_SPEED, 1, 1.5, -1)).result == M.MAV_RESULT_ACCEPTED
    assert path_speed() == pytest.approx(1.5)
    assert _ack(_long(leader, M.MAV_CMD_DO_CHANGE_SPEED, 1, -1, -1)).result == M.MAV_RESULT_ACCEPTED
    assert path_speed() == pytest.approx(1.5)  # still no change
    assert _ack(_long(leader, M.MAV_CMD_DO_CHANGE_SPEED, 0, -2, -1)).result == M.MAV_RESULT_ACCEPTED
    assert path_speed() == pytest.approx(0.5)  # back to the scenario's
    for kind in (2, 3):  # climb and descent speeds are not the horizontal speed
        replies = _long(leader, M.MAV_CMD_DO_CHANGE_SPEED, kind, 1.0, -1)
        assert _ack(replies).result == M.MAV_RESULT_DENIED and "speed type" in _texts(replies)
    assert path_speed() == pytest.approx(0.5)


def test_change_speed_means_what_mavlink_says_in_goto():
    """Out of formation the speed is the cruise speed; -2 is [guidance] cruise_m_s (2 m/s)."""
    link = _flying(1)
    g = link.step.guidance
    assert _ack(_long(link, M.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, math.nan, math.nan, 4.0)).result == 0
    assert _ack(_long(link, M.MAV_CMD_DO_CHANGE_SPEED, 1, 3.0, -1)).result == M.MAV_RESULT_ACCEPTED
    assert g.cruise == 3.0
    assert _ack(_long(link, M.MAV_CMD_DO_CHANGE_SPEED, 1, -1, -1)).result == M.MAV_RESULT_ACCEPTED
    assert g.cruise == 3.0
    assert _ack(_long(link, M.MAV_CMD_DO_CHANGE_SPEED, 1, -2, -1)).result == M.MAV_RESULT_ACCEPTED
    assert g.cruise == g.cfg.cruise_m_s == 2.0
    assert paths.nominal_speed(link.step.formation.path) == pytest.approx(0.5)  # the path was not touched


def test_a_follower_commanded_directly_leaves_the_formation_and_a_mode_change_brings_it_back():
    link = _flying(2)
    step = link.step
    assert _ack(_long(link, M.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, math.nan, math.nan, 4.0)).result == 0
    assert step.guidance.mode == "goto"
    assert _ack(_long(link, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 8)).result == 0
    assert step.guidance.mode == "formation" and step.guidance._rejoin is not None


def _upload(link, items, g=None):
    """The client's side of an upload: MISSION_COUNT, then each item asked for."""
    g = g or _gcs()
    replies = _send(link, g.mission_count_encode(link.mav.srcSystem, 1, len(items), 0), g)
    while replies and replies[0].get_type() == "MISSION_REQUEST_INT":
        seq = replies[0].seq
        replies = _send(link, g.mission_item_int_encode(link.mav.srcSystem, 1, seq, *items[seq]), g)
    return replies


def _wp(n_m, e_m, alt=2.0, command=M.MAV_CMD_NAV_WAYPOINT, p2=0.5):
    lat = int(round((-23.2102 + n_m * DEG_PER_M) * 1e7))
    lon = int(round((-45.8757 + e_m * DEG_PER_M / math.cos(math.radians(23.2102))) * 1e7))
    return (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 0, 1, 0.0, p2, 0.0, math.nan, lat, lon, alt, 0)


def test_a_mission_change_speed_item_takes_minus_one_and_minus_two_as_mavlink_defines_them():
    link = _flying()

    def speed_item(p2):
        return (M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1, p2, -1, 0, 0, 0, 0, 0)

    items = [_wp(5, 0), speed_item(3.0), _wp(5, 5), speed_item(-1), _wp(0, 5), speed_item(-2), _wp(0, 0)]
    (ack,) = _upload(link, items)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    speeds = [item.speed_m_s for item in link.step.guidance.mission]
    assert speeds == [None, 3.0, None, 2.0]  # an item's speed is a change from it on: -1 none, -2 cruise_m_s


def test_mission_upload_download_clear_and_refusals():
    link = _flying()
    items = [
        _wp(5, 0),
        (M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1, 3.0, -1, 0, 0, 0, 0, 0),
        _wp(5, 5),
        _wp(0, 5),
    ]
    (ack,) = _upload(link, items)
    assert ack.get_type() == "MISSION_ACK" and ack.type == M.MAV_MISSION_ACCEPTED
    g = link.step.guidance
    assert len(g.mission) == 3 and g.mission[1].speed_m_s == 3.0  # the speed applies from the next waypoint
    assert g.mission[0].r == pytest.approx((0.0, 5.0, 2.0), abs=0.02)
    gc = _gcs()
    (count,) = _send(link, gc.mission_request_list_encode(1, 1, 0), gc)
    assert count.count == 4
    (item,) = _send(link, gc.mission_request_int_encode(1, 1, 2, 0), gc)
    assert item.get_type() == "MISSION_ITEM_INT" and (item.x, item.y) == (items[2][8], items[2][9])
    # MISSION_CURRENT and MISSION_ITEM_REACHED count in the uploaded sequence numbers
    link.step.command(0.0, guidance.StartMission(1))
    out = _decode(link.telemetry(180, _state(), 2.0))
    cur = [m for m in out if m.get_type() == "MISSION_CURRENT"]
    assert cur and cur[0].seq == 2 and cur[0].total == 4 and cur[0].mission_state == M.MISSION_STATE_ACTIVE
    # an upload while the mission flies, and one with an item it cannot fly, change nothing
    (ack, *text) = _upload(link, [_wp(1, 1)])
    assert ack.type == M.MAV_MISSION_DENIED and "switch to hold" in _texts(text)
    _long(link, M.MAV_CMD_NAV_LOITER_UNLIM)
    (ack, *text) = _upload(link, [_wp(1, 1), _wp(2, 2, command=M.MAV_CMD_NAV_TAKEOFF)])
    assert ack.type == M.MAV_MISSION_UNSUPPORTED and "only NAV_WAYPOINT" in _texts(text) and len(g.mission) == 3
    (ack, *text) = _upload(link, [_wp(1, 900000)])
    assert ack.type == M.MAV_MISSION_DENIED and "max_goto_m" in _texts(text)
    replies = _send(link, gc.mission_count_encode(1, 1, 2, M.MAV_MISSION_TYPE_FENCE), gc)
    assert replies[0].type == M.MAV_MISSION_UNSUPPORTED
    # an item out of order is asked for again
    _send(link, gc.mission_count_encode(1, 1, 2, 0), gc)
    (req,) = _send(link, gc.mission_item_int_encode(1, 1, 1, *_wp(1, 1)), gc)
    assert req.get_type() == "MISSION_REQUEST_INT" and req.seq == 0
    (ack,) = _send(link, gc.mission_clear_all_encode(1, 1, 0), gc)
    assert ack.type == M.MAV_MISSION_ACCEPTED and g.mission == ()
    (count,) = _send(link, gc.mission_request_list_encode(1, 1, 0), gc)
    assert count.count == 0
    assert _ack(_long(link, M.MAV_CMD_MISSION_START, 0, 0)).result == M.MAV_RESULT_DENIED


def test_parameters_are_written_in_range_and_refusals_keep_the_value():
    link = _flying(2)
    gc = _gcs()
    law = link.step.cascade.law
    (pv,) = _send(link, gc.param_set_encode(2, 1, b"POS_K1", 3.0, M.MAV_PARAM_TYPE_REAL32), gc)
    assert pv.param_id == "POS_K1" and pv.param_value == 3.0 and law.gains.k1 == 3.0
    assert [e for e in link.step.events if e["event"] == "param"][0]["value"] == 3.0  # for metrics.json
    for bad, why in ((math.nan, "finite"), (1000.0, "must be in [0, 100]")):
        pv, text = _send(link, gc.param_set_encode(2, 1, b"POS_K1", bad, M.MAV_PARAM_TYPE_REAL32), gc)
        assert pv.param_value == 3.0 and why in text.text and law.gains.k1 == 3.0
    pv, text = _send(link, gc.param_set_encode(2, 1, b"CTRL_RATE_HZ", 50.0, M.MAV_PARAM_TYPE_REAL32), gc)
    assert pv.param_value == 90.0 and "read-only" in text.text
    (pv,) = _send(link, gc.param_set_encode(2, 1, b"FORM_ETA_M", 4.0, M.MAV_PARAM_TYPE_REAL32), gc)
    assert pv.param_value == 4.0
    slot = link.step.formation.slot(2, 100.0)[0]
    assert slot[0] == pytest.approx(-4.0)  # the follower's slot moved back to 4 m
    other = make_link(3).step.formation  # the scenario's formation, shared until a vehicle changes its own
    assert other.slot(2, 100.0)[0][0] == pytest.approx(-2.6)
    (pv,) = _send(link, gc.param_set_encode(2, 1, b"LIM_PHI_MAX_DEG", 20.0, M.MAV_PARAM_TYPE_REAL32), gc)
    assert math.degrees(law.limits.phi_max_rad) == pytest.approx(20.0)


def test_offboard_setpoints_local_and_global():
    link = _flying(2)
    gc = _gcs()
    mask_pos = 0b0000_1111_1111_1000  # position only (velocity, acceleration, yaw rate ignored)
    sp = gc.set_position_target_local_ned_encode(
        1000, 2, 1, M.MAV_FRAME_LOCAL_NED, mask_pos, 10.0, 5.0, -3.0, 0, 0, 0, 0, 0, 0, 0.0, 0
    )
    assert _send(link, sp, gc) == []
    assert _ack(_long(link, M.MAV_CMD_DO_SET_MODE, *mavutil.px4_map["OFFBOARD"])).result == M.MAV_RESULT_ACCEPTED
    ref = link.step.guidance.reference(0.1, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), None)
    assert ref.r == pytest.approx((5.0, 10.0, 3.0))  # NED (10, 5, -3) is ENU (5, 10, 3)
    lat, lon = int(round(-23.2102e7)), int(round(-45.8757e7))
    sp = gc.set_position_target_global_int_encode(
        1000,
        2,
        1,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mask_pos,
        lat + int(round(3 * DEG_PER_M * 1e7)),
        lon,
        4.0,
        0,
        0,
        0,
        0,
        0,
        0,
        0.0,
        0,
    )
    _send(link, sp, gc)
    ref = link.step.guidance.reference(0.2, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), None)
    assert ref.r == pytest.approx((0.0, 3.0, 4.0), abs=0.02)
    bad = gc.set_position_target_local_ned_encode(
        1000, 2, 1, M.MAV_FRAME_BODY_NED, mask_pos, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0.0, 0
    )
    refused = link.refused
    assert "only LOCAL_NED" in _texts(_send(link, bad, gc)) and link.refused == refused + 1
    link.step.guidance.reference(1.0, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), None)  # 0.8 s without a setpoint
    assert link.step.guidance.mode == "hold"
    assert "offboard setpoints stopped" in _texts(_decode(link.telemetry(90, _state(), 1.0)))


def test_long_reasons_go_out_in_statustext_chunks():
    link = _flying()
    replies = _int(
        link,
        M.MAV_CMD_DO_REPOSITION,
        M.MAV_FRAME_GLOBAL,
        -1,
        1,
        0,
        math.nan,
        int(round(-20.0e7)),
        int(round(-45.8757e7)),
        2.0,
    )
    chunks = [m for m in replies if m.get_type() == "STATUSTEXT"]
    assert (
        len(chunks) > 1
        and len({m.id for m in chunks}) == 1
        and [m.chunk_seq for m in chunks] == list(range(len(chunks)))
    )
    assert "farther than max_goto_m" in "".join(m.text for m in chunks)


def test_set_mode_message_pause_continue_set_current_and_other_systems():
    link = _flying()
    gc = _gcs()
    (ack,) = _send(link, gc.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4 << 16 | 3 << 24), gc)
    assert ack.command == M.MAVLINK_MSG_ID_SET_MODE and ack.result == M.MAV_RESULT_ACCEPTED
    assert link.step.guidance.mode == "hold"
    (ack, *text) = _send(link, gc.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4 << 16 | 5 << 24), gc)
    assert ack.result == M.MAV_RESULT_DENIED and "none of this vehicle's" in _texts(text)  # RTL is not ours
    _upload(link, [_wp(3, 0), _wp(3, 3), _wp(0, 3)])
    (cur,) = _send(link, gc.mission_set_current_encode(1, 1, 2), gc)
    assert cur.get_type() == "MISSION_CURRENT" and cur.seq == 2 and link.step.guidance.current == 2
    assert _ack(_long(link, M.MAV_CMD_DO_PAUSE_CONTINUE, 1)).result == M.MAV_RESULT_ACCEPTED  # continue: fly it
    assert link.step.guidance.mode == "mission" and link.step.guidance.current == 2
    assert _ack(_long(link, M.MAV_CMD_DO_PAUSE_CONTINUE, 0)).result == M.MAV_RESULT_ACCEPTED  # pause: hold
    assert link.step.guidance.mode == "hold"
    assert _ack(_long(link, M.MAV_CMD_DO_PAUSE_CONTINUE, 7)).result == M.MAV_RESULT_DENIED
    (ack,) = _send(link, gc.mission_set_current_encode(1, 1, 9), gc)[:1]
    assert ack.get_type() == "MISSION_ACK" and ack.type == M.MAV_MISSION_INVALID_SEQUENCE
    # commands for another system, or another component, are not ours: no answer, nothing done
    assert _long(link, M.MAV_CMD_NAV_LAND, target=2) == []
    other = gc.command_long_encode(1, 42, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
    assert _send(link, other, gc) == [] and link.step.guidance.mode == "hold"
