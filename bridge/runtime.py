"""What a node's process does between its setup and its flight loop."""

from __future__ import annotations

import gc
import os
import signal


class Stop(BaseException):
    """SIGTERM or SIGINT: the node finishes its flight cleanly and writes its reports.

    A BaseException, as KeyboardInterrupt is, so that a law's own `except Exception` (or the
    cascade's, which turns a law's errors into a LawFailure) does not take it for the law's
    error when the signal lands inside the law."""


def _raise_stop(signum, frame):
    raise Stop()


def stop_on_signals() -> None:
    """From now on SIGTERM and SIGINT raise Stop (in the main thread, wherever it is)."""
    signal.signal(signal.SIGTERM, _raise_stop)
    signal.signal(signal.SIGINT, _raise_stop)


def ignore_signals() -> None:
    """From now on SIGTERM and SIGINT are ignored: a second signal must not cut the reports short."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def start_flight() -> None:
    """Take the objects made so far out of the garbage collector's sight.

    Everything built before the flight (imported modules, JSBSim, the model, the laws,
    the sockets) lives as long as the process. Left in the collector's generations, it is
    walked again by every full collection, a few milliseconds of cold memory each time;
    frozen (gc.freeze) it is not, and collections look only at what the flight loop makes.
    The collector stays on for any cycle the loop does make. Measured here: 30 vehicles in
    lockstep went from 3.75x to 4.18x real time (medians of 4).
    """
    gc.collect()  # what the imports left behind goes now, not frozen forever
    gc.freeze()


def end_flight() -> None:
    """Give way to the nodes still flying (nice 19): a realtime fleet's vehicles start a
    few milliseconds apart, and one node's report and exit must not push another vehicle's
    last ticks past their deadlines. Where the kernel refuses, nothing changes."""
    try:
        os.nice(19)
    except (AttributeError, OSError):
        pass
