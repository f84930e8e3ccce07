"""MAVProxy, headless, steers vehicle 1 of a realtime fleet: modes, a waypoint file, a parameter.

MAVProxy 1.8's `mode NAME` cannot set a PX4-style mode (it hands pymavlink PX4's
(base, main, sub) tuple as one float), so modes are set the way its own `long` command
sends them: DO_SET_MODE with PX4's numbers (docs/ground-station.md has the table).
Waits are on MAVProxy's output lines, each bounded by a generous limit; nothing is timed.
"""

import json
import queue
import subprocess
import threading
import time

import pytest

from tests.conftest import free_udp_port

pytestmark = pytest.mark.flight

# QGC WPL 110: seq, current, frame (3: global, relative altitude), command (16: waypoint),
# hold s, acceptance m, pass-through, yaw, lat, lon, alt, autocontinue. 4 m then 8 m north of the start.
WAYPOINTS = """QGC WPL 110
0\t1\t3\t16\t0\t0.5\t0\tnan\t-23.21016403\t-45.8757\t2.0\t1
1\t0\t3\t16\t0\t0.5\t0\tnan\t-23.21012806\t-45.8757\t2.0\t1
"""


class Lines:
    """A process's output, line by line, waited for without blocking forever."""

    def __init__(self, stream):
        self.q: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream):
        for raw in stream:
            self.q.put(raw.decode(errors="replace").rstrip())

    def wait_for(self, text: str, limit_s: float = 60.0) -> str:
        deadline = time.monotonic() + limit_s
        for line in self.seen:
            if text in line:
                self.seen.remove(line)
                return line
        while time.monotonic() < deadline:
            try:
                line = self.q.get(timeout=0.2)
            except queue.Empty:
                continue
            if text in line:
                return line
            self.seen.append(line)
        raise AssertionError(f"MAVProxy never printed {text!r}; it printed:\n" + "\n".join(self.seen[-40:]))


def _show_until(cmd, out, name, value, tries=50):
    for _ in range(tries):
        cmd(f"param show {name}")
        if out.wait_for(f"{name} ").split()[-1] == value:
            return
        time.sleep(0.2)
    raise AssertionError(f"{name} never showed {value}")


def test_mavproxy_switches_modes_loads_waypoints_and_sets_a_parameter(spawn, tmp_path):
    port = free_udp_port()
    (tmp_path / "square.txt").write_text(WAYPOINTS)
    run = tmp_path / "run"
    fleet = spawn(
        "-m",
        "bridge.launch",
        "--realtime",
        "--duration",
        "120",
        "--no-plots",
        "--no-rrd",
        "--api-port-base",
        "0",
        "--gcs",
        f"udpout:127.0.0.1:{port}",
        "--out",
        str(run),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    mp = spawn(
        "-m",
        "MAVProxy.mavproxy",
        f"--master=udpin:127.0.0.1:{port}",
        "--no-state",
        "--target-system",
        "1",
        cwd=tmp_path,
        stdin=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    out = Lines(mp.stdout)

    def cmd(line):
        mp.stdin.write((line + "\n").encode())
        mp.stdin.flush()

    out.wait_for("Detected vehicle 1:1")
    out.wait_for("Mode FOLLOWME")  # the mode line: formation
    out.wait_for("Received")  # the parameter list
    cmd("long DO_SET_MODE 29 4 3")  # hold
    out.wait_for("DO_SET_MODE: ACCEPTED")
    out.wait_for("Mode LOITER")
    cmd(f"wp load {tmp_path / 'square.txt'}")
    out.wait_for("MISSION_ACK: TYPE_MISSION: ACCEPTED")
    cmd("param set POS_K1 3.0")
    _show_until(cmd, out, "POS_K1", "3.0")  # the vehicle's PARAM_VALUE reached MAVProxy's cache
    cmd("param set POS_K1 500")  # out of range: refused, the value kept
    out.wait_for("POS_K1 must be in [0, 100], got 500")
    _show_until(cmd, out, "POS_K1", "3.0")
    cmd("long DO_SET_MODE 29 4 4")  # mission
    out.wait_for("Mode MISSION")
    out.wait_for("waypoint 1")  # MISSION_CURRENT: on to the second waypoint
    cmd("long DO_SET_MODE 29 4 13")  # no such mode of ours
    out.wait_for("DO_SET_MODE: DENIED")
    cmd("long DO_SET_MODE 29 4 8")  # back to the formation
    out.wait_for("Mode FOLLOWME")
    fleet.terminate()
    fleet.wait(60)
    m = json.loads((run / "metrics.json").read_text())
    ev = [e for e in m["events"] if e.get("vehicle") == 1]
    assert [e["mode"] for e in ev if e["event"] == "mode"] == ["hold", "mission", "formation"]
    params = [e for e in ev if e["event"] == "param"]
    assert [(p["name"], p["value"]) for p in params] == [("POS_K1", 3.0)]  # the refused one is not recorded
    assert [e["seq"] for e in ev if e["event"] == "mission_item_reached"][:1] == [0]
