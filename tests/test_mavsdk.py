"""MAVSDK (pip mavsdk >= 4, the native binding) steers a realtime fleet on vehicle 1's API port.

Waits are on what the vehicle reports (positions, modes, mission progress), each bounded by a
generous wall-clock limit that only a broken run reaches; nothing is timed. Slot errors are
judged afterwards on the run folder's trajectory, in simulated time.
"""

import csv
import json
import math
import subprocess
import sys

import pytest
from mavsdk.plugins.telemetry import FlightMode  # the test extra's mavsdk >= 4

from examples import steer_with_mavsdk
from tests.conftest import free_udp_port

pytestmark = pytest.mark.flight

SCENARIO = """
name = "mavsdk_steering"
duration_s = 150
[guidance]
cruise_m_s = 4.0
accel_m_s2 = 2.0
"""


def test_mavsdk_reads_steers_holds_and_flies_a_mission(tmp_path):
    base = free_udp_port()
    scenario = tmp_path / "steer.toml"
    scenario.write_text(SCENARIO)
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--realtime",
            "--scenario",
            str(scenario),
            "--no-plots",
            "--no-rrd",
            "--gcs",
            "none",
            "--api-port-base",
            str(base),
            "--out",
            str(run),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        seen = steer_with_mavsdk.run(base)
    finally:
        proc.terminate()
        proc.wait(60)
    assert seen["system_id"] == 1  # vehicle 1's API port: vehicle 1 alone
    start = seen["start"]
    assert start.latitude_deg == pytest.approx(-23.2102, abs=1e-3) and start.absolute_altitude_m == pytest.approx(
        2.0, abs=0.2
    )
    assert seen["yaw_deg"] == pytest.approx(90.0, abs=5.0)  # east, along its path
    assert seen["first_mode"] == FlightMode.FOLLOW_ME and seen["goto_mode"] == FlightMode.POSCTL
    assert seen["goto_error_m"] < 0.2
    assert seen["mission_end_error_m"] < 0.6 and seen["end"].relative_altitude_m == pytest.approx(3.0, abs=0.3)
    assert seen["downloaded_items"] == 4 and seen["after_mission_mode"] == FlightMode.HOLD
    assert seen["offboard_mode"] == FlightMode.OFFBOARD and seen["offboard_error_m"] < 0.2
    assert seen["final_mode"] == FlightMode.HOLD and seen["systems"] == 1
    m = json.loads((run / "metrics.json").read_text())
    reached = [e["seq"] for e in m["events"] if e["event"] == "mission_item_reached"]
    print("mission items reached:", reached)
    assert len(reached) == 4 and reached == sorted(set(reached))  # each waypoint once, in order
    modes = [e["mode"] for e in m["events"] if e["event"] == "mode" and e["vehicle"] == 1]
    # MAVSDK's goto switches to hold first, as for PX4; the mission ends in hold, offboard.stop() holds
    assert modes == ["hold", "goto", "hold", "mission", "hold", "offboard", "hold"], modes
    assert all(e["vehicle"] == 1 for e in m["events"] if e["event"] == "mode")  # the followers stayed in formation
    # Followers keep their slots off the leader's actual position while it is held at the goto
    # target: judged on the last second before the mission started, in simulated time.
    t_hold = next(e["t_s"] for e in m["events"] if e["event"] == "mode" and e["mode"] == "mission")
    with open(run / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    by = {}
    for r in rows:
        t = float(r["t_s"])
        if t_hold - 1.0 <= t < t_hold:
            by.setdefault(t, {})[int(r["vehicle"])] = (float(r["x_east_m"]), float(r["y_north_m"]), float(r["z_up_m"]))
    assert by
    slots = {2: (-2.6, -1.5, 0.0), 3: (-2.6, 1.5, 0.0)}
    worst = 0.0
    for pos in by.values():
        if len(pos) == 3:
            for i, s in slots.items():
                want = tuple(pos[1][k] + s[k] for k in range(3))
                worst = max(worst, math.dist(pos[i], want))
    print(f"followers' worst slot error off the held leader: {worst:.4f} m")
    assert worst < 0.1, f"a follower was {worst:.3f} m from its slot off the held leader"
