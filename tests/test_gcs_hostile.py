"""Bad input on a vehicle's API port: a flood of commands, and unsigned or forged ones on a signed fleet."""

import json
import math
import os
import random
import signal
import socket
import subprocess
import sys

import pytest

from bridge import mavlink_io
from bridge.mavlink_io import mavlink2 as M
from nodes import signing
from sil import launch
from tests.conftest import free_udp_port

pytestmark = pytest.mark.flight


def _launcher(out, *args):
    return subprocess.Popen(
        [sys.executable, "-m", "bridge.launch", "--out", str(out), "--no-plots", "--no-rrd", "--seed", "5", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def _stop(proc):
    if proc.poll() is None:
        proc.terminate()
    try:
        proc.wait(60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _api_socket():
    """A socket on a free port, the API port vehicle 1 streams to; and that port."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", free_udp_port()))
    sock.settimeout(60.0)  # generous: a stalled machine delays, it does not fail
    return sock, sock.getsockname()[1]


def _flood(g, rng):
    """Commands no vehicle carries out: refused, or answered without changing the flight."""
    kind = rng.randrange(6)
    if kind == 0:
        return g.command_long_encode(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0)
    if kind == 1:  # a goto 5000 km away: DENIED by max_goto_m
        return g.command_int_encode(
            1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, math.nan, int(20e7), int(-45e7), 2.0
        )
    if kind == 2:
        return g.param_set_encode(1, 1, b"POS_K1", math.nan, M.MAV_PARAM_TYPE_REAL32)
    if kind == 3:
        return g.command_long_encode(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 99, 99, 0, 0, 0, 0)
    if kind == 4:
        return g.command_long_encode(1, 1, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1, math.inf, -1, 0, 0, 0, 0)
    return g.mission_request_int_encode(1, 1, rng.randrange(100), 0)


def test_a_flood_of_10000_commands_leaves_a_lockstep_flight_as_it_was(tmp_path):
    # 90 s of lockstep flight (several seconds of wall time) to throw the flood into, so that
    # a stall of this test process cannot leave the flight over before the first command
    clean = launch.run(duration_s=90.0, seed=5, out=tmp_path / "clean", plots=False, rrd=False)
    sock, port = _api_socket()
    p = _launcher(tmp_path / "flood", "--duration", "90", "--api-port-base", str(port))
    g, rng = M.MAVLink(None, srcSystem=255, srcComponent=190), random.Random(1)
    try:
        _, node = sock.recvfrom(4096)  # vehicle 1's first telemetry: the flight is under way
        for _ in range(10_000):
            sock.sendto(_flood(g, rng).pack(g), node)
        assert p.wait(120) == 0
    finally:
        sock.close()
        _stop(p)
    assert (clean.out / "trajectory.csv").read_bytes() == (tmp_path / "flood" / "trajectory.csv").read_bytes()
    report = json.loads((tmp_path / "flood" / "vehicle1.json").read_text())
    assert report["gcs_requests"] > 0 and report["gcs_refused"] > 0  # answered, refused, and nothing else
    m = json.loads((tmp_path / "flood" / "metrics.json").read_text())
    assert not [e for e in m["events"] if e["event"] in ("mode", "param", "command")]


def test_a_signed_fleet_carries_out_only_commands_signed_with_its_key(tmp_path):
    key = tmp_path / "key"
    key.write_bytes(os.urandom(32))
    sock, port = _api_socket()
    p = _launcher(
        tmp_path / "run",
        "--realtime",
        "--duration",
        "120",
        "--gcs",
        "none",
        "--api-port-base",
        str(port),
        "--sign-key",
        str(key),
    )
    plain = M.MAVLink(None, srcSystem=255, srcComponent=190)
    forger = M.MAVLink(None, srcSystem=255, srcComponent=190)
    signing.sign_outgoing(forger, os.urandom(32))
    good = M.MAVLink(None, srcSystem=255, srcComponent=190)
    signing.sign_outgoing(good, signing.load_key(key))
    rx = mavlink_io.parser()

    def hold(mav):
        return mav.command_long_encode(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 29, 4, 3, 0, 0, 0, 0).pack(mav)

    try:
        _, node = sock.recvfrom(4096)
        for _ in range(5):
            sock.sendto(hold(plain), node)
            sock.sendto(hold(forger), node)
        sock.sendto(
            good.command_long_encode(
                1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
            ).pack(good),
            node,
        )
        acks = []
        while not acks:  # the signed request's ACK comes after any the others would have had
            buf, _ = sock.recvfrom(4096)
            acks = [m for m in mavlink_io.parse_datagram(rx, buf) if m.get_type() == "COMMAND_ACK"]
        assert [a.command for a in acks] == [M.MAV_CMD_REQUEST_MESSAGE]  # no ACK for what was not signed
        sock.sendto(hold(good), node)
        while True:
            buf, _ = sock.recvfrom(4096)
            acks = [m for m in mavlink_io.parse_datagram(rx, buf) if m.get_type() == "COMMAND_ACK"]
            if acks:
                assert acks[0].command == M.MAV_CMD_DO_SET_MODE and acks[0].result == M.MAV_RESULT_ACCEPTED
                break
    finally:
        sock.close()
        _stop(p)
    report = json.loads((tmp_path / "run" / "vehicle1.json").read_text())
    assert report["faults"]["signing_unsigned"] >= 5 and report["faults"]["signing_bad_signature"] >= 5
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert [e["mode"] for e in m["events"] if e["event"] == "mode"] == ["hold"]  # once: the signed command
