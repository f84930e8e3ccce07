"""Work done aside: a call run in a forked child process while the launcher goes on.

After a flight the launcher merges the tlogs, computes the metrics, writes the recording
and draws the figures, each a CPU's work; with the CPUs idle once the fleet has landed, the
figures are drawn in children forked from the launcher (which holds the trajectory's
columns already) while the launcher does the rest. A child shares nothing back but whether
it succeeded: what it makes is files.

A fork is taken only where it is safe: on Linux, and with no other thread running in the
process (a Dask worker has some; a thread holding a lock at the fork would
leave the child waiting on it for ever). Elsewhere the call runs at once, in this process,
and fails the same way.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import traceback
from typing import Callable

ERROR_BYTES = 4000  # the end of the child's traceback that the error carries


class AsideError(RuntimeError):
    """The call failed: the message names the work and its exception; from a child, the
    child's traceback follows (in this process, the exception is the cause)."""


class Aside:
    """A call under way in a child process (or done already, in this one). wait() once."""

    def __init__(self, what: str, pid: int | None, pipe: int | None):
        self.what, self._pid, self._pipe = what, pid, pipe

    def wait(self) -> None:
        """Wait for the call to end; AsideError if it failed."""
        if self._pid is None:
            return
        pid, pipe, self._pid, self._pipe = self._pid, self._pipe, None, None
        assert pipe is not None
        with os.fdopen(pipe, "rb") as fh:
            told = fh.read().decode(errors="replace").strip()
        _, status = os.waitpid(pid, 0)
        code = os.waitstatus_to_exitcode(status)
        if code != 0:
            if told:  # the exception's own line first, then where it came from
                raise AsideError(f"{self.what} failed: {told.splitlines()[-1]}\n{told}")
            raise AsideError(
                f"{self.what} failed: " + (f"killed by signal {-code}" if code < 0 else f"exit status {code}")
            )

    def stop(self) -> None:
        """Kill the child if it still runs, and reap it (the flight failed or was interrupted)."""
        if self._pid is None:
            return
        pid, pipe, self._pid, self._pipe = self._pid, self._pipe, None, None
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        os.waitpid(pid, 0)
        if pipe is not None:
            os.close(pipe)


def can_fork() -> bool:
    """Whether a child can be forked safely here: Linux, and this thread the only one."""
    return sys.platform.startswith("linux") and threading.active_count() == 1


def start(call: Callable[[], object], what: str) -> Aside:
    """Run call() in a forked child (what: the work, as an error names it); where a fork is
    not safe (can_fork()), run it at once in this process. Its failure is an AsideError
    either way (here, raised at once, the exception as its cause; a child's, by wait())."""
    if not can_fork():
        try:
            call()
        except Exception as exc:
            raise AsideError(f"{what} failed: {type(exc).__name__}: {exc}") from exc
        return Aside(what, None, None)
    for stream in (sys.stdout, sys.stderr):  # nothing buffered here is written twice
        stream.flush()
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: the call, then out at once (no atexit, no parent's buffers flushed)
        code = 0
        try:
            os.close(read_end)
            call()
        except BaseException:
            code = 1
            try:
                os.write(write_end, traceback.format_exc()[-ERROR_BYTES:].encode())
            except OSError:
                pass
        finally:
            exit_now(code)
    os.close(write_end)
    return Aside(what, pid, read_end)


def exit_now(code: int) -> None:
    """A forked child's way out: what it printed is flushed, then os._exit(code) (no atexit
    handler and none of the parent's buffered output runs or is written twice)."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(code)
