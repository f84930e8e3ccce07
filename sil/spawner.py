"""Warm starts for the fleet's nodes: a fork server.

Starting a node cold is starting an interpreter and importing numpy, JSBSim, pymavlink and
the project: about 0.1-0.2 s of CPU each, most of the CPU of a short flight. A Spawner
starts one server process that has done those imports once, and forks each node from it:
`spawn()` returns a handle that behaves as the subprocess.Popen of `python -m module args`
would (pid, stdin, stdout, poll, wait, send_signal, kill, returncode), with the node in a
process group of its own, its stdin, stdout and stderr where asked, the descriptors it is
handed at the numbers they had (a lane's), the environment, working directory, CPU and
scheduling policy asked for. The server reaps its children and reports their exit codes.

A sweep's worker keeps one Spawner for all its flights (analysis/sweep.py); the launcher
takes one with `launch.run(spawner=...)`. Nodes behind a wrapper command (another host)
are started cold, as before.
"""

from __future__ import annotations

import fcntl
import gc
import importlib
import io
import json
import os
import resource
import runpy
import select
import signal
import socket
import subprocess
import sys
import time
import warnings

from sil import aside

WARM = ("numpy", "jsbsim", "pymavlink.dialects.v20.common", "nodes.simnode", "nodes.node", "sil.pack", "bridge.launch")
_MAX_FDS = 64
_HIGH_FD = 512  # received descriptors are parked above this before they take their numbers


class SpawnerError(RuntimeError):
    """The fork server could not be started, or has gone."""


class Spawner:
    def __init__(self, warm=WARM, timeout_s: float = 60.0):
        t0 = time.monotonic()
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        # The server ends, and stops its nodes, when this end of the socket closes: when this
        # process ends, however it ends, and whichever thread started it.
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sil.spawner", str(theirs.fileno()), *warm],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        theirs.close()
        self.sock = ours
        self.exits: dict[int, int] = {}
        self._pending: list[dict] = []
        reply = self._reply("ready", timeout_s)
        if reply is None:
            self.close()
            raise SpawnerError("the fork server did not start")
        self.started_s = time.monotonic() - t0  # wall time until the server was ready (s)

    def _read(self, timeout: float | None) -> bool:
        """Read one message if one comes within timeout (s); False if none did."""
        r, _, _ = select.select([self.sock], [], [], timeout)
        if not r:
            return False
        data = self.sock.recv(65536)
        if not data:
            raise SpawnerError(f"the fork server (pid {self.proc.pid}) has gone")
        msg = json.loads(data)
        if "exit" in msg:
            self.exits[msg["exit"]] = msg["rc"]
        else:
            self._pending.append(msg)
        return True

    def _reply(self, key: str, timeout_s: float) -> dict | None:
        deadline = time.monotonic() + timeout_s
        while True:
            for i, msg in enumerate(self._pending):
                if key in msg:
                    return self._pending.pop(i)
            left = deadline - time.monotonic()
            if left <= 0 or not self._read(left):
                return None

    def drain(self, timeout: float = 0.0) -> None:
        """Take in the exit reports that have come (waiting up to timeout s for the first)."""
        if self._read(timeout):
            while self._read(0.0):
                pass

    def spawn(
        self,
        module: str,
        args: list[str],
        *,
        env: dict,
        cwd: str | None = None,
        stderr_fd: int,
        pass_fds: tuple[int, ...] = (),
        batch: bool = False,
        cpu: int | None = None,
    ) -> "WarmProcess":
        stdin_r, stdin_w = os.pipe()
        stdout_r, stdout_w = os.pipe()
        req = {
            "module": module,
            "args": list(args),
            "env": env,
            "cwd": cwd or os.getcwd(),
            "batch": batch,
            "cpu": cpu,
            "fd_numbers": list(pass_fds),
        }
        try:
            socket.send_fds(self.sock, [json.dumps(req).encode()], [stdin_r, stdout_w, stderr_fd, *pass_fds])
        except OSError as exc:
            raise SpawnerError(f"the fork server (pid {self.proc.pid}) has gone: {exc}") from None
        finally:
            os.close(stdin_r)
            os.close(stdout_w)
        reply = self._reply("pid", 30.0)
        if reply is None:
            os.close(stdin_w)
            os.close(stdout_r)
            raise SpawnerError("the fork server did not answer")
        return WarmProcess(self, reply["pid"], os.fdopen(stdin_w, "wb"), os.fdopen(stdout_r, "rb", buffering=0))

    def cpu_s(self) -> float:
        """CPU time (s) of the server and of every node of it that has ended."""
        self.sock.send(json.dumps({"usage": True}).encode())
        reply = self._reply("usage", 30.0)
        if reply is None:
            raise SpawnerError("the fork server did not answer")
        return reply["usage"]

    def alive(self) -> bool:
        return self.proc.poll() is None

    def close(self) -> None:
        try:
            self.sock.send(json.dumps({"quit": True}).encode())
        except OSError:
            pass
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.sock.close()


class WarmProcess:
    """The Popen-like handle of a node forked by a Spawner."""

    def __init__(self, spawner: Spawner, pid: int, stdin, stdout):
        self.spawner, self.pid, self.stdin, self.stdout = spawner, pid, stdin, stdout
        self.returncode: int | None = None
        self.args = f"warm {pid}"

    def poll(self) -> int | None:
        if self.returncode is None:
            self.spawner.drain(0.0)
            self.returncode = self.spawner.exits.pop(self.pid, None)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
            self.spawner.drain(0.05 if left is None else min(0.05, left))
        rc = self.returncode
        assert rc is not None  # poll() found it
        return rc

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


# --- the server ------------------------------------------------------------------------------
def _serve(sock: socket.socket, warm: list[str]) -> None:
    for name in warm:
        importlib.import_module(name)
    # What the imports made is frozen before any fork: a child's collections (a node's
    # runtime.start_flight() makes a full one) then walk only what the child makes, and do
    # not write every object's header, which would copy every page of the heap.
    gc.collect()
    gc.freeze()
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    sock.send(json.dumps({"ready": True}).encode())
    children: set[int] = set()
    while True:
        r, _, _ = select.select([sock, wake_r], [], [])  # type: ignore[type-var]  # a socket and a pipe fd: both selectable
        if wake_r in r:
            os.read(wake_r, 4096)
        while children:  # reap whoever has ended
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            children.discard(pid)
            sock.send(json.dumps({"exit": pid, "rc": os.waitstatus_to_exitcode(status)}).encode())
        if sock in r:
            try:
                data, fds, _, _ = socket.recv_fds(sock, 65536, _MAX_FDS)
            except OSError:
                data, fds = b"", []
            if not data:  # the launcher has gone: so do its nodes
                for pid in children:
                    try:
                        os.kill(pid, signal.SIGTERM)
                    except ProcessLookupError:
                        pass
                return
            req = json.loads(data)
            if req.get("quit"):
                return
            if req.get("usage"):  # CPU time of the server and of the nodes it has reaped, s
                own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
                sock.send(json.dumps({"usage": own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime}).encode())
                continue
            sys.stdout.flush()
            sys.stderr.flush()
            pid = os.fork()
            if pid == 0:
                _child(req, fds, [sock.fileno(), wake_r, wake_w])
            for fd in fds:
                os.close(fd)
            children.add(pid)
            sock.send(json.dumps({"pid": pid}).encode())


def _child(req: dict, fds: list[int], server_fds: list[int]) -> None:
    """In the forked node: become `python -m module args`, then exit with its code."""
    code = 1
    try:
        from sil.fleet import _die_with_parent

        _die_with_parent()  # as a cold node dies with its launcher, this one dies with the server
        warnings.filterwarnings("ignore", ".*found in sys.modules after import of package", RuntimeWarning)
        signal.set_wakeup_fd(-1)
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        for fd in server_fds:
            os.close(fd)
        os.setpgid(0, 0)
        parked = [fcntl.fcntl(fd, fcntl.F_DUPFD, _HIGH_FD) for fd in fds]
        for fd in fds:
            os.close(fd)
        stdin_fd, stdout_fd, stderr_fd, *passed = parked
        for src, dst in ((stdin_fd, 0), (stdout_fd, 1), (stderr_fd, 2)):
            os.dup2(src, dst)
            os.close(src)
        for src, dst in zip(passed, req["fd_numbers"], strict=True):
            os.dup2(src, dst)  # the number the launcher named in the node's GO line
            os.close(src)
        sys.stdin = io.TextIOWrapper(io.FileIO(0, "r", closefd=False))
        sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), line_buffering=True)
        sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), line_buffering=True)
        os.environ.clear()
        os.environ.update(req["env"])
        for p in reversed([p for p in req["env"].get("PYTHONPATH", "").split(os.pathsep) if p]):
            if p not in sys.path:
                sys.path.insert(0, p)  # as the interpreter would have at start-up
        os.chdir(req["cwd"])
        if req["batch"] and hasattr(os, "SCHED_BATCH"):
            try:
                os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
            except OSError:
                pass
        if req["cpu"] is not None:
            try:
                os.sched_setaffinity(0, {req["cpu"]})
            except OSError:
                pass
        sys.argv = [req["module"], *req["args"]]
        _set_name(process_name(req["module"], req["args"]))
        try:
            runpy.run_module(req["module"], run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as exc:
            if exc.code is None:
                code = 0
            elif isinstance(exc.code, int):
                code = exc.code
            else:
                print(exc.code, file=sys.stderr)
                code = 1
    except BaseException:  # noqa: BLE001 - whatever ends the node, the server hears its code
        import traceback

        traceback.print_exc()
    finally:
        aside.exit_now(code)


def process_name(module: str, args: list[str]) -> str:
    """What ps and top call a warm node (its command line is the server's): the module's
    last name and the vehicle, e.g. "simnode3", "node12"; at most 15 characters (Linux's)."""
    vehicle = args[args.index("--vehicle") + 1] if "--vehicle" in args[:-1] else ""
    return f"{module.rsplit('.', 1)[-1]}{vehicle}"[:15]


def _set_name(name: str) -> None:
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(15, name.encode(), 0, 0, 0)  # PR_SET_NAME
    except (OSError, AttributeError):
        pass  # not Linux: the name is only for people reading ps


if __name__ == "__main__":
    _serve(socket.socket(fileno=int(sys.argv[1])), sys.argv[2:])
