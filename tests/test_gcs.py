"""What a ground station asks on connect, answered by the controller's GCS link (no sockets)."""

import math

import pytest

from bridge.xplane import SimState
from controllers import mavlink_io
from aircraft import model as aircraft_model
from controllers.gcs import GroundStationLink, vehicle_type
from controllers.mavlink_io import mavlink2


@pytest.fixture
def link():
    x8 = aircraft_model.load("gyro200_x8")
    return GroundStationLink(mavlink_io.encoder(2), {"POS_K1": 6.29, "POS_K3": 6.29, "LIM_F_MAX_N": 40.0}, 90.0,
                             mav_type=vehicle_type(len(x8.rotors)))


def _gcs():
    return mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)


def _decode(packets):
    p = mavlink_io.parser()
    return [m for pkt in packets for m in p.parse_buffer(pkt) or []]


def test_param_request_list_returns_every_gain(link):
    g = _gcs()
    replies = _decode(link.handle(_decode([g.param_request_list_encode(2, 1).pack(g)])[0]))
    assert [m.param_id for m in replies] == ["POS_K1", "POS_K3", "LIM_F_MAX_N"]
    assert all(m.param_count == 3 for m in replies) and replies[2].param_value == 40.0


def test_param_read_by_name_and_set_is_read_only(link):
    g = _gcs()
    (r,) = _decode(link.handle(_decode([g.param_request_read_encode(2, 1, b"POS_K3", -1).pack(g)])[0]))
    assert r.param_id == "POS_K3" and r.param_index == 1
    (r,) = _decode(link.handle(_decode([g.param_set_encode(2, 1, b"POS_K1", 99.0, 9).pack(g)])[0]))
    assert r.param_value == pytest.approx(6.29)


def test_mission_list_is_empty_and_commands_are_acknowledged(link):
    g = _gcs()
    (r,) = _decode(link.handle(_decode([g.mission_request_list_encode(2, 1).pack(g)])[0]))
    assert r.get_type() == "MISSION_COUNT" and r.count == 0 and r.target_system == 255
    cmd = g.command_long_encode(2, 1, mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0, 1, 0, 0, 0, 0, 0, 0)
    (r,) = _decode(link.handle(_decode([cmd.pack(g)])[0]))
    assert r.get_type() == "COMMAND_ACK" and r.result == mavlink2.MAV_RESULT_ACCEPTED
    cmd = g.command_long_encode(2, 1, mavlink2.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 10)
    (r,) = _decode(link.handle(_decode([cmd.pack(g)])[0]))
    assert r.result == mavlink2.MAV_RESULT_UNSUPPORTED


def test_requests_for_another_vehicle_are_ignored(link):
    g = _gcs()
    assert link.handle(_decode([g.param_request_list_encode(3, 1).pack(g)])[0]) == []


def test_telemetry_stream(link):
    s = SimState(1.0, (10.0, 20.0, 2.0), (0.5, 0.0, 0.0), (0.0, 0.0, math.radians(90)), (0.0, 0.0, 0.0),
                 (math.radians(-23.2), math.radians(-45.9), 2.0), (0.1,) * 8)
    msgs = {m.get_type(): m for m in _decode(link.telemetry(0, s))}
    assert set(msgs) == {"HEARTBEAT", "SYS_STATUS", "ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT"}
    assert msgs["HEARTBEAT"].type == mavlink2.MAV_TYPE_OCTOROTOR
    lpn = msgs["LOCAL_POSITION_NED"]
    assert (lpn.x, lpn.y, lpn.z) == pytest.approx((20.0, 10.0, -2.0))  # north, east, down
    assert msgs["GLOBAL_POSITION_INT"].lat == round(-23.2e7) and msgs["GLOBAL_POSITION_INT"].hdg == 9000
    assert [m.get_type() for m in _decode(link.telemetry(1, s))] == []  # 10 Hz of 90 Hz frames
    assert msgs["LOCAL_POSITION_NED"].get_srcSystem() == 2


def test_heartbeat_type_follows_the_rotor_count():
    assert vehicle_type(len(aircraft_model.load("iris").rotors)) == mavlink2.MAV_TYPE_QUADROTOR
    assert vehicle_type(len(aircraft_model.load("gyro200_x8").rotors)) == mavlink2.MAV_TYPE_OCTOROTOR
    assert vehicle_type(6) == mavlink2.MAV_TYPE_HEXAROTOR and vehicle_type(5) == mavlink2.MAV_TYPE_GENERIC
