"""Starting, watching and stopping a fleet's 2N node processes.

Every process started here is stopped here: on success, on a dead node, on Ctrl-C, and
if the launcher itself dies (each child asks the kernel for SIGTERM when its parent goes).
"""

from __future__ import annotations

import ctypes
import json
import os
import selectors
import signal
import subprocess
import sys
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path

READY_TIMEOUT_S = 60.0
STOP_GRACE_S = 1.0
_PR_SET_PDEATHSIG = 1
_ADDR_NO_RANDOMIZE = 0x0040000  # <sys/personality.h>


class NodeFailed(RuntimeError):
    """A node died or misbehaved; the message names it."""


def _die_with_parent() -> None:
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def _preexec(same_layout: bool, batch: bool, cpu: int | None):
    """What a node's process sets up between fork and exec (all of it survives the exec).

    - It dies with the launcher (PR_SET_PDEATHSIG).
    - same_layout: no per-process address-space randomisation, so dozens of interpreters run
      the same code at the same addresses and the CPU's branch predictors and caches serve
      them all (measured here: 30 vehicles in lockstep went from 2.7x to 3.6x real time).
      Only for nodes that listen on loopback.
    - batch: SCHED_BATCH, the kernel's policy for throughput work. A node woken by a datagram
      then waits for the sender to block instead of preempting it halfway through its
      period, which saves context switches in a lockstep flight (3 vehicles: 49x -> 52x real
      time). Not for realtime flights, where the wake-up latency is the point.
    - cpu: pinned to that CPU (a lane's, bridge/lanes.py).
    """

    def setup() -> None:
        _die_with_parent()
        if same_layout:
            try:
                ctypes.CDLL("libc.so.6", use_errno=True).personality(_ADDR_NO_RANDOMIZE)
            except OSError:
                pass
        # Both are Linux's; elsewhere, and where the kernel says no, the node runs as it
        # would anyway: slower, not wrong.
        if batch and hasattr(os, "SCHED_BATCH"):
            try:
                os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
            except OSError:
                pass
        if cpu is not None and hasattr(os, "sched_setaffinity"):
            try:
                os.sched_setaffinity(0, {cpu})
            except OSError:
                pass

    return setup


@dataclass
class Node:
    name: str  # "sim 2", "controller 1"
    proc: subprocess.Popen
    log_path: Path
    ready: tuple[str, int] | None = None  # host and first port of the READY line
    ports: tuple[int, ...] = ()  # every port the READY line named
    done: bool = False
    buf: bytes = b""
    status: dict = field(default_factory=dict)
    # vehicle -> (its STALL report, the launcher's monotonic time of its start)
    stalls: dict = field(default_factory=dict)

    @property
    def at(self) -> tuple[str, int]:
        """Its host and first port, once it is READY."""
        if self.ready is None:
            raise NodeFailed(f"{self.name} has not said READY")
        return self.ready

    def describe_exit(self) -> str:
        rc = self.proc.returncode
        how = f"was killed by signal {-rc}" if rc is not None and rc < 0 else f"exited with code {rc}"
        tail = ""
        try:
            lines = self.log_path.read_text(errors="replace").strip().splitlines()
            if lines:
                tail = f": {lines[-1]}"
        except OSError:
            pass
        return f"{self.name} (pid {self.proc.pid}) {how}{tail}"


_FLYING: "weakref.WeakSet[Fleet]" = weakref.WeakSet()  # this process's fleets in flight (a sweep worker flies one)


def stop_all() -> int:
    """SIGTERM every node of every fleet this process is flying (from another thread: a sweep
    stopped by Ctrl-C); each fleet's launcher then fails its flight and reaps them. The
    number of nodes signalled."""
    n = 0
    for f in list(_FLYING):
        for node in f.nodes:
            if node.proc.poll() is None:
                try:
                    node.proc.send_signal(signal.SIGTERM)
                    n += 1
                except ProcessLookupError:
                    pass
    return n


class Fleet:
    def __init__(self, log_dir: Path, prefix: list[str] | None = None, spawner=None):
        self.log_dir = log_dir
        self.spawner = spawner  # a sil.spawner.Spawner: local nodes are forked warm from it
        self.nodes: list[Node] = []
        self.sel = selectors.DefaultSelector()
        self.prefix = prefix or []
        _FLYING.add(self)

    def start(
        self,
        name: str,
        module: str,
        args: list[str],
        wrapper: list[str] | None = None,
        *,
        same_layout: bool = False,
        batch: bool = False,
        cpu: int | None = None,
        pass_fds: tuple[int, ...] = (),
    ) -> Node:
        """Start `python -m module args`, behind `wrapper` (e.g. ip netns exec NS) if given;
        same_layout, batch and cpu as in _preexec; pass_fds: descriptors it inherits."""
        log_path = self.log_dir / f"{name.replace(' ', '')}.log"
        log = open(log_path, "ab")
        cmd = [*(wrapper or []), sys.executable, "-m", module, *args]
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        # Its own process group (Ctrl-C in a terminal reaches the launcher, which stops the
        # fleet in order) but the launcher's session, so the fleet shares one scheduler
        # autogroup instead of each node competing as a session of its own.
        if self.spawner is not None and not wrapper:
            proc = self.spawner.spawn(
                module, args, env=env, stderr_fd=log.fileno(), pass_fds=pass_fds, batch=batch, cpu=cpu
            )
        else:
            proc = subprocess.Popen(
                cmd,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=log,
                preexec_fn=_preexec(same_layout, batch, cpu),
                process_group=0,
                env=env,
                pass_fds=pass_fds,
            )
        log.close()
        node = Node(name, proc, log_path)
        os.set_blocking(proc.stdout.fileno(), False)
        self.sel.register(proc.stdout, selectors.EVENT_READ, node)
        self.nodes.append(node)
        return node

    def _lines(self, node: Node) -> list[str]:
        try:
            chunk = node.proc.stdout.read() if node.proc.stdout is not None else b""
        except (BlockingIOError, ValueError):
            return []
        if not chunk:
            return []
        node.buf += chunk
        *lines, node.buf = node.buf.split(b"\n")
        return [ln.decode(errors="replace") for ln in lines]

    def pump(self, timeout: float, on_status=None, on_ticks=None) -> None:
        """Read what the nodes printed (READY, STATUS, TICKS, DONE) for up to `timeout` s;
        on_status(node) after a STATUS, on_ticks(node, ticks, missed, late_ms, vehicle or None)
        after a TICKS."""
        for key, _ in self.sel.select(timeout):
            node = key.data
            for line in self._lines(node):
                if line.startswith("READY "):
                    _, host, *ports = line.split()
                    node.ports = tuple(int(x) for x in ports)
                    node.ready = (host, node.ports[0])
                elif line.startswith("STATUS "):
                    node.status = json.loads(line[7:])
                    if on_status:
                        on_status(node)
                elif line.startswith("TICKS "):  # a realtime sim node's timing (bridge/overrun.py)
                    _, ticks, missed, late, *vehicle = line.split()  # a pack names the vehicle
                    if on_ticks:
                        on_ticks(node, int(ticks), int(missed), float(late), int(vehicle[0]) if vehicle else None)
                elif line.startswith("STALL "):  # a vehicle's own period stopped returning (nodes/stall.py)
                    report = json.loads(line[6:])
                    node.stalls[report["vehicle"]] = (report, time.monotonic() - report["for_s"])
                elif line.startswith("UNSTALL "):
                    node.stalls.pop(json.loads(line[8:])["vehicle"], None)
                elif line == "DONE":
                    node.done = True

    def wait_ready(self, nodes: list[Node]) -> None:
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not all(n.ready for n in nodes):
            self.check_alive()
            if time.monotonic() > deadline:
                late = ", ".join(n.name for n in nodes if not n.ready)
                raise NodeFailed(f"{late} did not become ready in {READY_TIMEOUT_S:.0f} s")
            self.pump(0.05)

    def stalled(self, pump: bool = True) -> tuple[str, float] | None:
        """(words, seconds) for the vehicle whose own period stopped returning first, if any:
        when a lockstep fleet fails, that vehicle is the cause, not the ones that waited for it."""
        if pump:
            self.pump(0.0)
        stalls = [s for n in self.nodes for s in n.stalls.values()]
        if not stalls:
            return None
        report, since = min(stalls, key=lambda s: s[1])
        for_s = time.monotonic() - since
        return (
            f"vehicle {report['vehicle']}'s {report['what']} has not returned for {for_s:.0f} s "
            f"at t = {report['t_s']:.3f} s; the fleet stopped waiting for it"
        ), for_s

    def check_stalls(self, limit_s: float) -> None:
        """NodeFailed naming a vehicle whose own period has run for limit_s (a pack's vehicles
        wait for no one, so only this ends a pack whose law never returns)."""
        stalled = self.stalled(pump=False)
        if stalled is not None and stalled[1] >= limit_s:
            raise NodeFailed(stalled[0])

    def check_alive(self, may_finish: tuple[Node, ...] = ()) -> None:
        """Raise NodeFailed naming the first node that died; those in may_finish may exit 0."""
        for n in self.nodes:
            rc = n.proc.poll()
            if rc is not None and not (rc == 0 and any(n is m for m in may_finish)):
                raise NodeFailed(n.describe_exit())

    def send_line(self, node: Node, line: str) -> None:
        try:
            stdin = node.proc.stdin
            if stdin is None:
                raise BrokenPipeError(f"{node.name} has no stdin")
            stdin.write(line.encode() + b"\n")
            stdin.flush()
        except (BrokenPipeError, OSError):
            raise NodeFailed(node.describe_exit()) from None

    def stop(self) -> None:
        """SIGTERM every live node, SIGKILL what is left after the grace time, reap all."""
        _FLYING.discard(self)
        for n in self.nodes:
            if n.proc.poll() is None:
                try:
                    n.proc.send_signal(signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + STOP_GRACE_S
        for n in self.nodes:
            try:
                n.proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                n.proc.kill()
        for n in self.nodes:
            try:
                n.proc.wait(2.0)
            except subprocess.TimeoutExpired:
                pass
            for pipe in (n.proc.stdin, n.proc.stdout):
                try:
                    if pipe is not None:
                        pipe.close()
                except (OSError, BrokenPipeError):
                    pass
        self.sel.close()
