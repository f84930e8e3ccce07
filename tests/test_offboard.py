"""Offboard from a pymavlink script on vehicle 2's API port: setpoints first, then the mode; the
follower leaves the formation, flies to them, and holds when they stop.

Waits are on what the vehicle sends, each bounded by a generous wall-clock limit; the
0.5 s timeout itself is the vehicle's, in simulated time, and is not timed here.
"""

import json
import math
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from tests.conftest import free_udp_port, until_message

pytestmark = pytest.mark.flight
M = mavutil.mavlink
POSITION_ONLY = 0b0000_1101_1111_1000  # type_mask: use x, y, z and yaw; ignore the rest


def test_offboard_setpoints_fly_a_follower_out_and_it_holds_when_they_stop(tmp_path):
    base = free_udp_port()  # vehicle 2's API port; the fleet's base is one below
    run = tmp_path / "run"
    fleet = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--realtime",
            "--duration",
            "120",
            "--no-plots",
            "--no-rrd",
            "--gcs",
            "none",
            "--api-port-base",
            str(base - 1),
            "--out",
            str(run),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{base}", source_system=255, source_component=190)
    try:
        hb = conn.wait_heartbeat(timeout=60)
        assert hb is not None and conn.target_system == 2  # vehicle 2's port: base - 1 + 2 - 1

        def set_mode(main, sub=0):
            conn.mav.command_long_send(
                2, 1, M.MAV_CMD_DO_SET_MODE, 0, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, 0, 0, 0, 0
            )
            return until_message(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_DO_SET_MODE)

        assert set_mode(6).result == M.MAV_RESULT_DENIED  # no setpoint yet: refused, as PX4 does
        here = until_message(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED")
        target = (here.x + 3.0, here.y, -3.0)  # 3 m north of it, 3 m up (NED)

        def setpoint():
            conn.mav.set_position_target_local_ned_send(
                0, 2, 1, M.MAV_FRAME_LOCAL_NED, POSITION_ONLY, *target, 0, 0, 0, 0, 0, 0, math.radians(90), 0
            )

        for _ in range(5):
            setpoint()
            time.sleep(0.05)
        assert set_mode(6).result == M.MAV_RESULT_ACCEPTED
        hb = until_message(conn, lambda m: m.get_type() == "HEARTBEAT")  # sent at once on the change
        assert mavutil.mode_string_v10(hb) == "OFFBOARD"
        deadline = time.monotonic() + 60
        while True:  # a script streams its setpoints while the vehicle flies to them
            setpoint()
            m = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.05)
            if m is not None and math.dist((m.x, m.y, m.z), target) < 0.1:
                break
            assert time.monotonic() < deadline, "never reached the offboard setpoint"
        text = until_message(conn, lambda m: m.get_type() == "STATUSTEXT" and "offboard setpoints stopped" in m.text)
        assert "holding" in text.text
        hb = until_message(conn, lambda m: m.get_type() == "HEARTBEAT")
        assert mavutil.mode_string_v10(hb) == "LOITER"
        still = until_message(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED")
        assert math.dist((still.x, still.y, still.z), target) < 0.3  # it holds where it was sent
        assert set_mode(4, 8).result == M.MAV_RESULT_ACCEPTED  # back into the formation
    finally:
        conn.close()
        fleet.terminate()
        fleet.wait(60)
    m = json.loads((run / "metrics.json").read_text())
    two = [e for e in m["events"] if e.get("vehicle") == 2]
    assert [e["mode"] for e in two if e["event"] == "mode"] == ["offboard", "hold", "formation"]
    assert [e["event"] for e in two if e["event"] == "offboard_timeout"] == ["offboard_timeout"]
    assert not [e for e in m["events"] if e["event"] == "mode" and e.get("vehicle") != 2]  # the others flew on
