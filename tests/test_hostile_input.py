"""Hostile input on every socket of a flying fleet, signed MAVLink under attack, dead nodes."""

import os
import random
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aircraft import model as aircraft_model
from bridge import mavlink_io, netio, trajectory
from bridge.mavlink_io import mavlink2
from bridge.tlog import _records
from nodes import signing
from nodes.controller import ControllerNode
from sil import launch
from sil import scenario as scenario_mod
from tests.conftest import children_of, node_pids, udp_ports_of

X8_ROTORS = len(aircraft_model.load().rotors)  # the default airframe's rotor records

pytestmark = pytest.mark.flight


def _launcher(out: Path, *args) -> subprocess.Popen:
    # process pairs (--pack 0): these tests find each node's process, and its ports, by its module
    return subprocess.Popen(
        [sys.executable, "-m", "bridge.launch", "--out", str(out), "--no-plots", "--no-rrd", "--seed", "5"]
        + ["--pack", "0", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_rows(path: Path, rows: int, proc, timeout=60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if path.exists() and len(trajectory.read_rows(path, X8_ROTORS)) > rows:
            return
        time.sleep(0.02)
    raise AssertionError(f"{path} never reached {rows} rows")


def _finish(proc) -> str:
    try:
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return out


def _garbage(rng: random.Random) -> bytes:
    kind = rng.randrange(8)
    if kind == 0:
        return rng.randbytes(rng.randrange(0, 700))
    if kind == 1:  # DATA of a plausible shape: random records, some of them throttles
        recs = b"".join(
            struct.pack(
                "<i8f", rng.choice([1, 3, 16, 17, 20, 21, 25, 26, 99]), *(rng.uniform(-1e3, 1e3) for _ in range(8))
            )
            for _ in range(rng.randrange(1, 6))
        )
        return b"DATA" + bytes([rng.randrange(256)]) + recs
    if kind == 2:
        return b"RREF\x00" + rng.randbytes(408)
    if kind == 3:
        return b"DREF\x00" + rng.randbytes(504)
    if kind == 4:
        return b"DSEL\x00" + rng.randbytes(4 * rng.randrange(1, 8))
    if kind == 5:
        return bytes([0xFD]) + rng.randbytes(rng.randrange(1, 300))  # MAVLink 2 magic, then noise
    mav = mavlink2.MAVLink(None, srcSystem=rng.choice([2, 3, 7, 200]), srcComponent=1)
    if kind == 6:  # well-formed MAVLink from a system that is not the leader
        return mav.local_position_ned_encode(rng.randrange(10**6), 1.0, 2.0, -3.0, 0, 0, 0).pack(mav)
    return mav.heartbeat_encode(2, 3, 0, 0, 0).pack(mav)


def _storm(launcher: subprocess.Popen, budget: int = 6000, seconds: float = 20.0) -> int:
    """Fire random datagrams at every UDP port of the fleet until it lands (bounded)."""
    rng = random.Random(1234)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent, end = 0, time.monotonic() + seconds
    # The nodes are up (they write rows) and keep their ports: look them up once, so the
    # storm is dense however fast the flight runs.
    pids = node_pids(launcher.pid, "nodes.simnode") + node_pids(launcher.pid, "nodes.node")
    ports = [p for ps in udp_ports_of(pids).values() for p in ps]
    try:
        while sent < budget and time.monotonic() < end and launcher.poll() is None:
            for port in ports:
                try:
                    tx.sendto(_garbage(rng), ("127.0.0.1", port))
                    sent += 1
                except OSError:
                    pass
            time.sleep(0.0002)
    finally:
        tx.close()
    return sent


def test_a_storm_of_random_datagrams_changes_nothing(tmp_path):
    clean = launch.run(duration_s=40.0, seed=5, out=tmp_path / "clean", plots=False, rrd=False)
    p = _launcher(tmp_path / "storm", "--duration", "40")
    _wait_rows(tmp_path / "storm" / "vehicle3.rows", 20, p)
    sent = _storm(p)
    out = _finish(p)
    assert p.returncode == 0, out
    assert sent > 500
    assert (clean.out / "trajectory.csv").read_bytes() == (tmp_path / "storm" / "trajectory.csv").read_bytes()
    m = (tmp_path / "storm" / "metrics.json").read_text()
    for kind in ("input_from_stranger", "state_from_stranger", "not_a_heard_vehicle"):
        assert kind in m  # counted, not silently swallowed


def _leader_packets(tlog: Path) -> list[bytes]:
    return [pkt for _, pkt in _records(tlog)] if tlog.exists() else []


def test_signed_links_reject_unsigned_forged_and_replayed_messages(tmp_path):
    key = tmp_path / "key"
    key.write_bytes(os.urandom(32))
    clean = launch.run(duration_s=30.0, seed=5, sign_key=key, out=tmp_path / "clean", plots=False, rrd=False)
    p = _launcher(tmp_path / "attacked", "--duration", "30", "--sign-key", str(key))
    _wait_rows(tmp_path / "attacked" / "vehicle3.rows", 200, p)
    spoof = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)  # pretends to be the leader, no key
    forger = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    signing.sign_outgoing(forger, os.urandom(32))
    forger.signing.timestamp = signing.now_timestamp() + 10**12  # far in the future
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for _ in range(200):
            if p.poll() is not None:
                break
            ports = [ps for pid, ps in udp_ports_of(node_pids(p.pid, "nodes.node")).items()]
            replays = _leader_packets(tmp_path / "attacked" / "vehicle1.tlog")[:50]
            for port in (x for ps in ports for x in ps):
                frame = random.randrange(10**5)
                for pkt in (
                    spoof.local_position_ned_encode(frame, 50.0, 50.0, -9.0, 0, 0, 0).pack(spoof),
                    forger.local_position_ned_encode(frame, 50.0, 50.0, -9.0, 0, 0, 0).pack(forger),
                    *replays[:3],
                ):
                    tx.sendto(pkt, ("127.0.0.1", port))
            time.sleep(0.005)
    finally:
        tx.close()
    out = _finish(p)
    assert p.returncode == 0, out
    assert (clean.out / "trajectory.csv").read_bytes() == (tmp_path / "attacked" / "trajectory.csv").read_bytes()
    m = (tmp_path / "attacked" / "metrics.json").read_text()
    for kind in ("signing_unsigned", "signing_bad_signature", "signing_replay"):
        assert kind in m, kind


def test_verifier_signature_before_timestamp():
    key = os.urandom(32)
    leader = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    signing.sign_outgoing(leader, key)
    forger = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    signing.sign_outgoing(forger, b"\x01" * 32)
    forger.signing.timestamp = signing.now_timestamp() + 10**12
    v = signing.Verifier(key)
    rx = mavlink_io.parser()

    def msg(m):
        (out,) = mavlink_io.parse_datagram(rx, m.local_position_ned_encode(1, 0, 0, 0, 0, 0, 0).pack(m))
        return out

    first = msg(leader)
    assert v.check(first)
    assert not v.check(msg(forger)) and v.rejected["bad_signature"] == 1
    assert v.check(msg(leader))  # the real leader is not locked out by the forged far-future stamp
    assert not v.check(first) and v.rejected["replay"] == 1
    plain = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    assert not v.check(msg(plain)) and v.rejected["unsigned"] == 1


def test_key_file_forms(tmp_path):
    raw = tmp_path / "raw"
    raw.write_bytes(bytes(range(32)))
    assert signing.load_key(raw) == bytes(range(32))
    phrase = tmp_path / "phrase"
    phrase.write_text("correct horse battery staple\n")
    assert len(signing.load_key(phrase)) == 32
    with pytest.raises(signing.SigningError, match="cannot read"):
        signing.load_key(tmp_path / "missing")
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--sign-key",
            str(tmp_path / "missing"),
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2 and "--sign-key" in res.stderr and not (tmp_path / "run").exists()


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_the_leader_link_handler_never_raises(buf):
    node = _bare_node()
    node.inp.on_datagram(buf, 0)


_NODE = None


def _bare_node():
    global _NODE
    if _NODE is None:
        a, b = netio.udp_socket(), netio.udp_socket()
        _NODE = ControllerNode(2, scenario_mod.Scenario(), xp_sock=a, mav_sock=b, sim_addr=("127.0.0.1", 9))
    return _NODE


@pytest.fixture(scope="module", autouse=True)
def _close_bare_node():
    yield
    global _NODE
    if _NODE is not None:
        _NODE.simlink.sock.close()
        _NODE.inp.sock.close()
        _NODE = None


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_tlog_reader_stops_cleanly_on_any_bytes(tmp_path_factory, buf):
    path = tmp_path_factory.mktemp("tlog") / "x.tlog"
    path.write_bytes(buf)
    for ts, pkt in _records(path):
        assert isinstance(ts, int) and pkt[0] in (0xFD, 0xFE)


@pytest.mark.parametrize(
    "module,vehicle,name",
    [
        ("nodes.simnode", 1, "sim 1"),
        ("nodes.simnode", 3, "sim 3"),
        ("nodes.node", 1, "controller 1"),
        ("nodes.node", 2, "controller 2"),
    ],
)
def test_killing_any_node_stops_the_fleet_and_loses_nothing(module, vehicle, name, tmp_path):
    """The launcher notices the death and stops the rest of the fleet by itself (a 600 s
    flight ends at once, exit 1); how fast is the benchmark's to measure, not a test's."""
    out = tmp_path / "run"
    p = _launcher(out, "--duration", "600")
    try:
        _wait_rows(out / "vehicle2.rows", 300, p)
        (pid,) = node_pids(p.pid, module, vehicle)
        os.kill(pid, signal.SIGKILL)
        p.wait(120)  # far below the 600 s the flight would have taken
    finally:
        text = _finish(p)
    assert p.returncode == 1 and name in text and "killed by signal 9" in text
    assert not children_of(p.pid)
    traj = trajectory.read(out / "trajectory.csv")
    rows = {v: int((traj["vehicle"] == v).sum()) for v in (1, 2, 3)}
    assert min(rows.values()) > 100  # vehicles in lockstep may be a few frames apart when one dies
    logged = {v: len(trajectory.read_rows(out / f"vehicle{v}.rows", X8_ROTORS)) for v in (1, 2, 3)}
    assert rows == logged  # every complete row each node wrote is in the merged file
    dump = subprocess.run(
        [sys.executable, "-m", "pymavlink.tools.mavlogdump", "--types", "LOCAL_POSITION_NED", str(out / "flight.tlog")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert dump.returncode == 0 and dump.stdout.count("LOCAL_POSITION_NED") > 100


def test_a_malformed_lane_in_the_go_line_is_named(spawn):
    p = spawn("-m", "nodes.node", "--vehicle", "2", "--announce", stdin=subprocess.PIPE, text=True)
    assert p.stdout.readline().startswith("READY ")
    p.stdin.write('GO {"sim": ["127.0.0.1", 9], "lane": {"turn": [3]}}\n')
    p.stdin.flush()
    assert p.wait(30) == 2
    err = p.stderr.read()
    assert "lane entry is malformed" in err and "Traceback" not in err
