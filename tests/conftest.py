"""Shared fixtures. Every socket a test opens is closed; every process it starts is stopped."""

import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from bridge import netio


@pytest.fixture
def udp_pair():
    """Two bound loopback UDP sockets, closed after the test."""
    a, b = netio.udp_socket("127.0.0.1", 0), netio.udp_socket("127.0.0.1", 0)
    a.settimeout(2.0)
    b.settimeout(2.0)
    yield a, b
    a.close()
    b.close()


def until_message(conn, predicate, limit_s: float = 60.0):
    """The first message from pymavlink connection `conn` that satisfies predicate, waited for
    up to a generous wall-clock limit (a bound on a hang, not a timing)."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        msg = conn.recv_match(blocking=True, timeout=0.5)
        if msg is not None and predicate(msg):
            return msg
    raise AssertionError("the vehicle never sent what was waited for")


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture
def spawn():
    """Start `python -m ...` processes; every one is stopped (and reaped) after the test."""
    procs = []

    def start(*args, **kw):
        kw.setdefault("stdout", subprocess.PIPE)
        kw.setdefault("stderr", subprocess.PIPE)
        p = subprocess.Popen([sys.executable, *args], start_new_session=True, **kw)
        procs.append(p)
        return p

    yield start
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    deadline = time.monotonic() + 3.0
    for p in procs:
        try:
            p.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        for f in (p.stdout, p.stderr, p.stdin):
            if f:
                f.close()


# A flight's metrics.json as launch.summary reads it: a 3-vehicle lockstep triangle (tests
# of the summary override what they are about).
SUMMARY_METRICS = {
    "flown_s": 20.0,
    "duration_s": 20.0,
    "settle_time_s": 2.5,
    "realtime_factor": None,
    "links": [],
    "vehicles": 3,
    "law": "tracking",
    "mode": "lockstep",
    "steady_error_m": 0.0057,
    "settle_band_m": 0.05,
    "max_tilt_deg": 29.4,
    "thrust_min_n": 20.6,
    "thrust_max_n": 24.1,
    "link_loss_total": 0,
    "control_rate_hz": 90.0,
    "crashes": [],
}


def summary_of(metrics: dict) -> str:
    """launch.summary's text for a flight whose metrics are SUMMARY_METRICS updated by `metrics`."""
    from sil import launch

    return launch.summary(
        launch.RunResult(out="run", metrics=dict(SUMMARY_METRICS, **metrics), checks=[], returncode=0)
    )


def stop_sessions(procs, grace_s: float = 20.0) -> None:
    """Stop processes started with start_new_session=True, each with its whole group:
    SIGTERM, then SIGKILL for any still there after grace_s."""
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(grace_s)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def children_of(pid: int) -> list[int]:
    """Every live descendant of pid (from /proc)."""
    kids = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
                if fields[0] != "Z":
                    kids.setdefault(int(fields[1]), []).append(int(entry))
            except OSError:
                continue
    out, todo = [], [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def udp_ports_of(pids: list[int]) -> dict[int, list[int]]:
    """Local UDP ports of the sockets each process holds (from /proc)."""
    inode_port = {}
    with open("/proc/net/udp") as fh:
        next(fh)
        for line in fh:
            f = line.split()
            inode_port[f[9]] = int(f[1].split(":")[1], 16)
    out = {}
    for pid in pids:
        ports = []
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                try:
                    target = os.readlink(f"/proc/{pid}/fd/{fd}")
                except OSError:
                    continue
                if target.startswith("socket:[") and target[8:-1] in inode_port:
                    ports.append(inode_port[target[8:-1]])
        except OSError:
            continue
        out[pid] = ports
    return out


def node_pids(launcher_pid: int, module: str, vehicle: int | None = None) -> list[int]:
    """pids of the launcher's nodes of `module` (nodes.simnode / nodes.node), started
    cold (by their command line) or forked warm by sil/spawner.py (by their name)."""
    from sil.spawner import process_name

    out = []
    short = module.rsplit(".", 1)[-1]
    for pid in children_of(launcher_pid):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                cmd = fh.read().split(b"\0")
            with open(f"/proc/{pid}/comm") as fh:
                comm = fh.read().strip()
        except OSError:
            continue
        if vehicle is None:
            warm = comm.startswith(short) and comm[len(short) :].isdigit()
        else:
            warm = comm == process_name(module, ["--vehicle", str(vehicle)])
        cold = (
            module.encode() in cmd
            and b"sil.spawner" not in cmd
            and (vehicle is None or (b"--vehicle" in cmd and cmd[cmd.index(b"--vehicle") + 1] == str(vehicle).encode()))
        )
        if warm or cold:
            out.append(pid)
    return out


def _near(text: str):
    """A quoted figure as (value, tolerance): what rounds to it at the digits it is quoted to."""
    digits = len(text.split(".")[1]) if "." in text else 0
    return float(text), 0.5 * 10**-digits + 1e-12


def documented_scenario_figures() -> dict[str, dict]:
    """docs/scenarios.md's table of shipped scenarios: {name: {"sil": (steady, settle), "model":
    (steady, settle)}}, each figure a (value, tolerance) or ("<", bound)."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text()
    table = text.split("## The scenarios in `runs/scenarios/`", 1)[1]
    out = {}
    for name, sil, model in re.findall(r"^\| `(\w+)` \| ([^|]+) \| ([^|]+) \|", table, re.M):

        def parse(cell):
            steady, settle = re.match(r"\s*(<?\s*[\d.]+) m / ([\d.]+) s", cell).groups()
            return (("<", float(steady[1:])) if steady.startswith("<") else _near(steady)), _near(settle)

        out[name] = {"sil": parse(sil), "model": parse(model)}
    return out


def assert_near_documented(figure, value, what: str) -> None:
    if figure[0] == "<":
        assert value < figure[1], f"{what}: {value} is not < {figure[1]} as documented"
    else:
        assert abs(value - figure[0]) <= figure[1], f"{what}: {value} is not the documented {figure[0]}"


def skip_unless_compiled_expected() -> None:
    """Skip unless setup.py's optional compiled modules must be in use here: a C compiler is
    found and $FORMATION_SIL_PURE_PYTHON does not rule them out."""
    import shutil
    import sysconfig

    from bridge import compiled

    compiler = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(compiler) is None:
        pytest.skip(f"no C compiler ({compiler}) here: the install runs the Python paths alone")
    if not compiled.wanted():
        pytest.skip(f"${compiled.VARIABLE} is set: the Python paths alone run")
