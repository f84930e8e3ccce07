"""The live view (--view): it hears the fleet as a ground station does, draws it in Rerun,
counts what it drops, and leaves no process behind."""

import os
import socket
import time
import urllib.request

import numpy as np
import pytest
import rerun.chunk as rerun_chunk  # noqa: E402  (the view extra, part of the test extra)

from bridge import mavlink_io, trajectory
from sil import launch, live, recording
from sil import scenario as scenario_mod


def test_the_view_reads_a_vehicles_telemetry_in_enu():
    sc = scenario_mod.load("paper_triangle")
    fleet = live.Fleet(sc)
    mav = mavlink_io.encoder(2)
    r_enu, euler = (1.5, -2.0, 3.25), (0.1, -0.2, 2.0)  # m; roll, pitch, yaw (rad, NED)
    buf = mavlink_io.encode_local_position(mav, 4.2, r_enu, (0.0, 0.0, 0.0))
    buf += mavlink_io.encode_attitude(mav, 4.2, euler, (0.0, 0.0, 0.0))
    buf += b"\xfe\x00garbage"  # what does not start a MAVLink 2 packet ends the scan
    packets = mavlink_io.scan(buf, fleet.WIRES)
    assert [(mid, v) for mid, v, _ in packets] == [(32, 2), (30, 2)]
    for packet in packets:
        assert fleet.take(*packet)
    t, pos, att = fleet.frame()
    assert t == pytest.approx(4.2)
    np.testing.assert_allclose(pos[1], r_enu, atol=1e-6)
    assert np.isnan(pos[0]).all() and np.isnan(pos[2]).all()  # not heard from: not drawn
    np.testing.assert_allclose(att[1], euler, atol=1e-6)
    # level, the body's x axis (forward) points along the heading: yaw 2 rad clockwise from north
    q = recording.quaternions_xyzw(np.array([0.0]), np.array([0.0]), np.array([np.degrees(2.0)]))
    nose = live.rotate(q, np.array([[1.0, 0.0, 0.0]]))[0]
    np.testing.assert_allclose(nose, (np.sin(2.0), np.cos(2.0), 0.0), atol=1e-9)  # (east, north, up)


def test_the_fleet_is_drawn_at_the_newest_time_every_vehicle_has_reported():
    fleet = live.Fleet(scenario_mod.load("paper_triangle"))
    for v, times in ((1, (0.0, 0.1, 0.2, 0.3)), (2, (0.0, 0.1)), (3, (0.0, 0.1, 0.2))):  # lanes run apart
        mav = mavlink_io.encoder(v)
        for t in times:
            for packet in mavlink_io.scan(
                mavlink_io.encode_local_position(mav, t, (v, t, 1.0), (0, 0, 0)), fleet.WIRES
            ):
                fleet.take(*packet)
    t, pos, _ = fleet.frame()
    assert t == pytest.approx(0.1)
    np.testing.assert_allclose(pos, [(1, 0.1, 1), (2, 0.1, 1), (3, 0.1, 1)], atol=1e-6)


def test_in_realtime_a_silent_vehicle_is_not_waited_for_and_in_lockstep_it_is():
    def heard(stale_s):
        fleet = live.Fleet(scenario_mod.load("paper_triangle"), stale_s)
        for v, times, wall in ((1, (0.0, 0.1, 0.2), 10.0), (2, (0.0,), 5.0), (3, (0.0, 0.1, 0.2), 10.0)):
            mav = mavlink_io.encoder(v)
            for t in times:
                for p in mavlink_io.scan(mavlink_io.encode_local_position(mav, t, (v, t, 1.0), (0, 0, 0)), fleet.WIRES):
                    fleet.take(*p, wall_s=wall)  # vehicle 2 last heard 5 s of wall time ago
        return fleet.frame(wall_s=10.0)

    t, pos, _ = heard(1.0)
    assert t == pytest.approx(0.2)  # the others go on; vehicle 2 shown where it was last heard
    np.testing.assert_allclose(pos[1], (2, 0.0, 1), atol=1e-6)
    assert heard(None)[0] == pytest.approx(0.0)  # lockstep: waited for


def test_a_damaged_packet_is_not_drawn():
    mav = mavlink_io.encoder(1)
    good = mavlink_io.encode_local_position(mav, 1.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0))
    bad = bytearray(good)
    bad[12] ^= 0xFF  # a payload byte: the CRC no longer matches
    fleet = live.Fleet(scenario_mod.load("paper_triangle"))
    assert mavlink_io.scan(bytes(bad) + good, fleet.WIRES)[0][2][1:4] == pytest.approx((2.0, 1.0, -3.0))
    assert len(mavlink_io.scan(bytes(bad) + good, fleet.WIRES)) == 1


def test_the_queue_is_bounded_and_the_drops_are_counted():
    sc = scenario_mod.load("paper_triangle")
    sock = live._socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # a queue a few datagrams long
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for _ in range(200):
            tx.sendto(b"\0" * 1000, sock.getsockname())
        counts = {"datagrams": 0, "messages": 0, "dropped": 0}
        live._drain(sock, live.Fleet(sc), counts)
        sock.sendto(b"", sock.getsockname())  # as main() does at the end
        live._drain(sock, live.Fleet(sc), counts)
    finally:
        tx.close()
        sock.close()
    assert 0 < counts["datagrams"] < 200
    assert counts["datagrams"] + counts["dropped"] == 200
    assert "DROPPED" in live.summary({**counts, "frames": 1})


def _group_gone(pgid: int) -> bool:
    """True once no process of the group is left (a killed one may linger a moment as a
    zombie until it is reaped: waited for, up to a bound on a hang)."""
    for _ in range(100):
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_a_flight_with_the_live_view(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)  # the web viewer, whose page a test can fetch
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    started = []

    class Watched(live.LiveView):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            started.append(self)
            with urllib.request.urlopen(self.url.split("?")[0], timeout=30) as r:  # the viewer's page, live
                self.page = r.read().decode("utf-8", "replace")

    monkeypatch.setattr(live, "LiveView", Watched)
    out = tmp_path / "run"
    res = launch.run(duration_s=2.0, out=out, plots=False, rrd=False, view=True, view_port=0)
    assert res.returncode == 0, res.error
    (viewer,) = started
    assert "<html" in viewer.page.lower()
    lv = res.metrics["live_view"]
    # every vehicle streams a datagram every ninth period (10 Hz of 90) to the view, as to a GCS
    assert lv["datagrams"] >= 3 * 20 and lv["dropped"] == 0, lv
    assert lv["frames"] >= 1 and lv["frames"] + lv["superseded"] <= 21
    assert _group_gone(viewer.proc.pid), "the live view's process group outlived the flight"
    # what it drew: the vehicles where trajectory.csv has them at the drawn times (the truth
    # profile tells the truth; MAVLink carries float32)
    store = rerun_chunk.RrdReader(str(out / live.FILE)).stream().collect()
    df = store.reader(index=recording.TIMELINE, contents="/world/vehicles").to_pandas()
    col = next(c for c in df.columns if c.endswith("Points3D:positions"))
    traj = trajectory.read(out / "trajectory.csv")
    drawn = full = 0
    for t, pos in zip(df[recording.TIMELINE], df[col], strict=True):
        if pos is None or not len(pos):
            continue
        at = np.isclose(traj["t_s"], t.total_seconds(), atol=1e-6)
        want = np.column_stack([traj["x_east_m"][at], traj["y_north_m"][at], traj["z_up_m"][at]])
        got = np.stack(pos)
        if len(got) == len(want):  # every vehicle heard: in their order
            np.testing.assert_allclose(got, want, atol=1e-3)
            full += 1
        else:  # the first frames, before every vehicle was heard: each drawn one where it was
            assert np.min(np.linalg.norm(got[:, None] - want[None], axis=2), axis=1).max() < 1e-3
        drawn += 1
    assert drawn == lv["frames"] and full >= drawn - 2
