"""Off-the-shelf clients: pyxpudpserver flies a sim node; MAVProxy, headless, sees the fleet."""

import json
import os
import signal
import time

import pytest

from sil import launch
from tests.conftest import children_of, free_udp_port

pytestmark = pytest.mark.flight


def test_pyxpudpserver_subscribes_writes_throttles_and_the_vehicle_climbs(spawn):
    from pyxpudpserver import pyXPUDPServer as xp

    sim_port, client_port = free_udp_port(), free_udp_port()
    node = spawn("-m", "nodes.simnode", "--port", str(sim_port))
    time.sleep(1.0)
    assert node.poll() is None
    xp.initialiseUDP(("127.0.0.1", client_port), ("127.0.0.1", sim_port), "sil")
    xp.start()
    try:
        ref = "sim/flightmodel/position/elevation"
        xp.getData(ref)  # RREF subscription
        deadline = time.monotonic() + 10
        while xp.getData(ref) == 0.0 and time.monotonic() < deadline:
            time.sleep(0.05)
        z0 = xp.getData(ref)
        assert z0 == pytest.approx(2.0, abs=0.05)  # started in the air, holding at the hover throttle
        time.sleep(0.5)
        assert xp.getData(ref) == pytest.approx(2.0, abs=0.05)
        for j in range(8):
            xp.sendXPDref("sim/flightmodel/engine/ENGN_thro_use", j, 0.12)  # DREF, above hover (0.093)
        time.sleep(1.5)
        assert xp.getData(ref) > z0 + 1.0
    finally:
        xp.quit()


def test_a_realtime_fleet_flies_every_period_and_mavproxy_sees_every_vehicle(spawn, tmp_path):
    port = free_udp_port()
    gcs = spawn(
        "-m",
        "MAVProxy.mavproxy",
        f"--master=udpin:127.0.0.1:{port}",
        "--non-interactive",
        "--no-state",
        "--daemon",
        cwd=tmp_path,
    )
    time.sleep(2.0)
    res = launch.run(
        realtime=True, duration_s=5.0, gcs=f"udpout:127.0.0.1:{port}", out=tmp_path / "run", plots=False, rrd=False
    )
    os.killpg(gcs.pid, signal.SIGTERM)
    out = gcs.communicate(timeout=20)[0].decode(errors="replace")
    assert res.returncode == 0, res.error
    for sysid in (1, 2, 3):
        assert f"Detected vehicle {sysid}:1" in out, out
    m = res.metrics
    assert m["mode"] == "realtime" and m["flown_s"] == pytest.approx(5.0)
    # Paced to the wall clock, not as fast as possible: a stall can only make it slower, so
    # only the lower bound is checked (how well it holds 90 Hz is the benchmark's to say).
    assert m["wall_s"] >= 0.9 * 5.0
    for i in (1, 2, 3):
        sim = json.loads((tmp_path / "run" / f"sim{i}.json").read_text())
        assert sim["ticks"] >= 450  # every period of the 5 s at 90 Hz was stepped
    reports = [json.loads((tmp_path / "run" / f"vehicle{i}.json").read_text()) for i in (1, 2, 3)]
    assert all(r["gcs_requests"] > 0 for r in reports)  # MAVProxy asked, the nodes answered
    assert all(r["links"]["gcs"]["sent"] > 0 for r in reports)
    assert not children_of(os.getpid()) or all(p == gcs.pid for p in children_of(os.getpid()))


def test_no_ground_station_listening_does_not_stop_the_fleet(tmp_path):
    port = free_udp_port()  # nobody listens: ICMP port unreachable for every datagram
    res = launch.run(
        realtime=True, duration_s=2.0, gcs=f"udpout:127.0.0.1:{port}", out=tmp_path / "run", plots=False, rrd=False
    )
    assert res.returncode == 0, res.error
    assert res.metrics["flown_s"] == pytest.approx(2.0)
