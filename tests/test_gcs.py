"""What a ground station asks on connect, answered by the controller's GCS link (no sockets)."""

import itertools
import math
import random

import pytest

from aircraft import model as aircraft_model
from bridge import mavlink_io
from bridge.mavlink_io import mavlink2
from bridge.xplane import SimState
from controllers.step import VehicleStep
from nodes.gcs import GroundStationLink, vehicle_type
from sil import scenario as scenario_mod


def make_link(vehicle=2):
    """The GCS link of a vehicle of the paper's triangle (no sockets)."""
    sc = scenario_mod.load(scenario_mod.DEFAULT_SCENARIO)
    step = VehicleStep(vehicle, sc)
    return GroundStationLink(
        mavlink_io.encoder(vehicle), step, sc.tangent_frame(), 90.0, mav_type=vehicle_type(len(step.model.rotors))
    )


@pytest.fixture
def link():
    return make_link()


def _gcs():
    return mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)


def _decode(packets):
    p = mavlink_io.parser()
    return [m for pkt in packets for m in p.parse_buffer(pkt) or []]


def test_param_request_list_returns_every_gain(link):
    g = _gcs()
    replies = _decode(link.handle(_decode([g.param_request_list_encode(2, 1).pack(g)])[0]))
    names = [m.param_id for m in replies]
    assert names[:7] == ["FORM_VEHICLE", "FORM_LAW", "POS_K1", "POS_K2", "POS_K3", "POS_K4", "POS_KI"]
    assert {"LIM_PHI_MAX_DEG", "FORM_ETA_M", "FORM_GAMMA_M", "GUID_CRUISE_M_S"} <= set(names)
    assert all(m.param_count == len(names) for m in replies)
    assert replies[names.index("FORM_VEHICLE")].param_value == 2.0
    assert replies[names.index("POS_K1")].param_value == pytest.approx(link.step.cascade.law.gains.k1)


def test_param_read_by_name(link):
    g = _gcs()
    (r,) = _decode(link.handle(_decode([g.param_request_read_encode(2, 1, b"POS_K3", -1).pack(g)])[0]))
    assert r.param_id == "POS_K3" and r.param_index == 4


def _state():
    return SimState(
        1.0,
        (10.0, 20.0, 2.0),
        (0.5, 0.0, 0.0),
        (0.0, 0.0, math.radians(90)),
        (0.0, 0.0, 0.0),
        (math.radians(-23.2), math.radians(-45.9), 2.0),
        (0.1,) * 8,
    )


def _command(link, g, command, *params, kind="long", confirmation=0):
    p = list(params) + [0.0] * (7 - len(params))
    if kind == "long":
        msg = g.command_long_encode(2, 1, command, confirmation, *p)
    else:
        msg = g.command_int_encode(2, 1, 0, command, 0, 0, *p[:4], int(p[4]), int(p[5]), p[6])
    return _decode(link.handle(_decode([msg.pack(g)])[0]))


def test_mission_list_is_empty_at_first(link):
    g = _gcs()
    (r,) = _decode(link.handle(_decode([g.mission_request_list_encode(2, 1).pack(g)])[0]))
    assert r.get_type() == "MISSION_COUNT" and r.count == 0 and r.target_system == 255


@pytest.mark.parametrize("kind", ["long", "int"])
def test_every_command_gets_one_ack_with_the_true_result(link, kind):
    g = _gcs()
    ack, version = _command(link, g, mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, kind=kind)
    assert ack.get_type() == "COMMAND_ACK" and ack.result == mavlink2.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (255, 190)  # to the sender
    assert version.get_type() == "AUTOPILOT_VERSION"
    assert version.capabilities == (
        mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    )  # what it does
    (ack,) = _command(link, g, mavlink2.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10, kind=kind)
    assert ack.result == mavlink2.MAV_RESULT_UNSUPPORTED and ack.command == mavlink2.MAV_CMD_NAV_TAKEOFF
    # before any state: a streamed message cannot be sent yet
    (ack,) = _command(link, g, mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_ATTITUDE, kind=kind)
    assert ack.result == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED
    link.telemetry(0, _state())
    ack, att = _command(link, g, mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_ATTITUDE, kind=kind)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED and att.get_type() == "ATTITUDE" and att.time_boot_ms == 1000
    (ack,) = _command(link, g, mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_HIL_STATE, kind=kind)
    assert ack.result == mavlink2.MAV_RESULT_UNSUPPORTED
    for bad in (math.nan, -3.0, 1.5):
        (ack,) = _command(link, g, mavlink2.MAV_CMD_REQUEST_MESSAGE, bad, kind=kind)
        assert ack.result == mavlink2.MAV_RESULT_DENIED


def test_the_stream_follows_its_intervals_whatever_frames_come(link):
    """Frames skipped (a late realtime controller), repeated, or an interval changed on the
    way: a message goes out at frame k exactly when k is a multiple of its interval."""
    g, s = _gcs(), _state()
    att, hb = mavlink2.MAVLINK_MSG_ID_ATTITUDE, mavlink2.MAVLINK_MSG_ID_HEARTBEAT
    rng = random.Random(3)
    k, seen = 0, 0
    for n in range(600):
        k += rng.choice((0, 1, 1, 2, 5))
        if n == 300:
            (ack,) = _command(link, g, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, att, 77_778)  # 7 frames
            assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
        got = {m.id for m in _decode(link.telemetry(k, s))}
        assert (att in got) == (k % (9 if n < 300 else 7) == 0), k
        assert (hb in got) == (k % 90 == 0), k
        seen += att in got
    assert seen > 50


def test_set_message_interval_changes_the_stream(link):
    g = _gcs()
    s = _state()

    def frames_with(mid):
        return [k for k in range(180) if any(m.id == mid for m in _decode(link.telemetry(k, s)))]

    att = mavlink2.MAVLINK_MSG_ID_ATTITUDE
    assert frames_with(att)[:3] == [0, 9, 18]  # 10 Hz of 90 Hz frames
    (ack,) = _command(link, g, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, att, 500_000)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
    assert frames_with(att) == [0, 45, 90, 135]  # 2 Hz
    ack, interval = _command(link, g, mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL, att)
    assert interval.get_type() == "MESSAGE_INTERVAL" and interval.interval_us == 500_000
    (ack,) = _command(link, g, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED and frames_with(att) == []
    (ack,) = _command(link, g, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, att, 0)
    assert frames_with(att)[:2] == [0, 9]  # the default again
    (ack,) = _command(link, g, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, att, 1000)  # faster than a period
    assert frames_with(att) == list(range(180))
    for bad in (math.nan, -5.0):
        (ack,) = _command(link, g, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, att, bad)
        assert ack.result == mavlink2.MAV_RESULT_DENIED
    (ack,) = _command(link, g, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink2.MAVLINK_MSG_ID_HIL_STATE, 1e5)
    assert ack.result == mavlink2.MAV_RESULT_UNSUPPORTED


def test_a_repeated_command_is_answered_again_and_other_components_are_ignored(link):
    g = _gcs()
    for confirmation in (0, 1, 2):
        ack, _ = _command(link, g, mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, confirmation=confirmation)
        assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
    msg = g.command_long_encode(2, 42, mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0, 1, 0, 0, 0, 0, 0, 0)
    assert link.handle(_decode([msg.pack(g)])[0]) == []


def test_requests_for_another_vehicle_are_ignored(link):
    g = _gcs()
    assert link.handle(_decode([g.param_request_list_encode(3, 1).pack(g)])[0]) == []


def test_telemetry_stream(link):
    s = SimState(
        1.0,
        (10.0, 20.0, 2.0),
        (0.5, 0.0, 0.0),
        (0.0, 0.0, math.radians(90)),
        (0.0, 0.0, 0.0),
        (math.radians(-23.2), math.radians(-45.9), 2.0),
        (0.1,) * 8,
    )
    msgs = {m.get_type(): m for m in _decode(link.telemetry(0, s))}
    assert set(msgs) == {
        "HEARTBEAT",
        "SYS_STATUS",
        "ATTITUDE",
        "LOCAL_POSITION_NED",
        "GLOBAL_POSITION_INT",
        "HOME_POSITION",
        "EXTENDED_SYS_STATE",
        "GPS_RAW_INT",
    }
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


@pytest.mark.flight
def test_a_pymavlink_ground_station_requests_messages_and_rates_over_udp(tmp_path):
    """A realtime fleet streams to a pymavlink ground station on a UDP port; the station asks
    vehicle 1 for AUTOPILOT_VERSION and slows its ATTITUDE to 2 Hz. Spacing is judged on the
    messages' own time_boot_ms (simulated time), not on a clock."""
    import socket
    import subprocess
    import sys

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(30.0)  # generous: a stalled machine delays, it does not fail
    port = sock.getsockname()[1]
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--realtime",
            "--duration",
            "8",
            "--no-plots",
            "--no-rrd",
            "--gcs",
            f"udpout:127.0.0.1:{port}",
            "--out",
            str(tmp_path / "run"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    g, rx = _gcs(), mavlink_io.parser()
    try:

        def messages():
            while True:
                buf, addr = sock.recvfrom(4096)
                for m in mavlink_io.parse_datagram(rx, buf):
                    yield m, addr

        stream = messages()
        addr = next(a for m, a in stream if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1)
        sock.sendto(
            g.command_long_encode(
                1, 1, mavlink2.MAV_CMD_REQUEST_MESSAGE, 0, mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
            ).pack(g),
            addr,
        )
        got = set()
        for m, _ in stream:
            if m.get_srcSystem() == 1 and m.get_type() == "COMMAND_ACK":
                assert m.command == mavlink2.MAV_CMD_REQUEST_MESSAGE and m.result == mavlink2.MAV_RESULT_ACCEPTED
                got.add("ack")
            if m.get_srcSystem() == 1 and m.get_type() == "AUTOPILOT_VERSION":
                got.add("version")
            if got == {"ack", "version"}:
                break
        sock.sendto(
            g.command_long_encode(
                1, 1, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mavlink2.MAVLINK_MSG_ID_ATTITUDE, 500_000, 0, 0, 0, 0, 0
            ).pack(g),
            addr,
        )
        for m, _ in stream:
            if m.get_srcSystem() == 1 and m.get_type() == "COMMAND_ACK":
                assert m.result == mavlink2.MAV_RESULT_ACCEPTED
                break
        stamps = []
        for m, _ in stream:
            if m.get_srcSystem() == 1 and m.get_type() == "ATTITUDE":
                stamps.append(m.time_boot_ms)
                if len(stamps) == 4:
                    break
        gaps = [b - a for a, b in itertools.pairwise(stamps[1:])]  # the first may straddle the change
        assert gaps == [500, 500]
    finally:
        proc.terminate()
        proc.wait(30)
        sock.close()


def test_what_clients_need_before_they_treat_a_node_as_a_vehicle(link):
    s = _state()
    msgs = {m.get_type(): m for m in _decode(link.telemetry(0, s))}
    st = msgs["SYS_STATUS"]
    gps_bit = mavlink2.MAV_SYS_STATUS_SENSOR_GPS
    assert st.onboard_control_sensors_present & gps_bit and st.onboard_control_sensors_enabled & gps_bit
    present = st.onboard_control_sensors_present
    assert st.onboard_control_sensors_health & present == present  # every one healthy
    home = msgs["HOME_POSITION"]
    assert home.latitude == round(-23.2e7) and home.altitude == 2000 and (home.x, home.y, home.z) == (20.0, 10.0, -2.0)
    assert msgs["EXTENDED_SYS_STATE"].landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR  # 2 m up
    gps = msgs["GPS_RAW_INT"]
    assert gps.fix_type == mavlink2.GPS_FIX_TYPE_3D_FIX and gps.lat == round(-23.2e7) and gps.vel == 50
    assert gps.cog == 9000  # moving east
    moved = s._replace(r=(30.0, 20.0, 0.1), geodetic=(s.geodetic[0], s.geodetic[1], 0.1))
    later = {m.get_type(): m for m in _decode(link.telemetry(90, moved))}
    assert (later["HOME_POSITION"].x, later["HOME_POSITION"].y) == (20.0, 10.0)  # home stays where it started
    assert later["EXTENDED_SYS_STATE"].landed_state == mavlink2.MAV_LANDED_STATE_ON_GROUND
    g = _gcs()
    ack, home = _command(link, g, mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_HOME_POSITION)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED and home.get_type() == "HOME_POSITION" and home.x == 20.0
