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
