"""Naming a controller node's own stall, so a stalled fleet blames the node that stopped.

In lockstep every node waits for others: a law that never returns on vehicle 2 leaves the
leader waiting for vehicle 2's batch reports and vehicle 3 waiting for the leader, and the
first to give up (after `nodes.simlink.GIVE_UP_S`) is a vehicle that was only waiting.
So each controller process runs a `StallWatch`: a daemon thread that looks, twice a
second, at the vehicles the process flies. A vehicle whose control period (the per-vehicle
step, `ControllerNode.control`) has been running for `REPORT_AFTER_S` is reported on
stdout as

    STALL {"vehicle": 2, "what": "law 'hang:Hang'", "t_s": 2.0, "for_s": 2.0}

(`what` is "law '<name>'" when the main thread is inside the law's `update`, else "per-vehicle
step"), and `UNSTALL {"vehicle": 2}` when it returns. The launcher (sil/fleet.py) keeps the
newest report of each node and, when the flight fails, names the stalled vehicle instead
of the ones that timed out waiting for it. The flight loop pays three attribute stores a
period (`ControllerNode.busy_t`, `busy_since`); the watch reads them and the main thread's stack.
"""

from __future__ import annotations

import json
import sys
import threading
import time

REPORT_AFTER_S = 2.0  # a period this long is a stall; well under GIVE_UP_S, so it is reported first
POLL_S = 0.5


def _in_law(law, frame) -> bool:
    """True if `frame` (the main thread's innermost) is inside `law.update`."""
    code = getattr(type(law).update, "__code__", None)
    while frame is not None:
        if frame.f_code is code:
            return True
        frame = frame.f_back
    return False


def stall_line(vehicle: int, what: str, t_s: float, for_s: float) -> str:
    return "STALL " + json.dumps({"vehicle": vehicle, "what": what, "t_s": round(t_s, 6), "for_s": round(for_s, 3)})


class StallWatch:
    """Watches `nodes` (ControllerNode, each with `busy_since`, `busy_t` and `step`) from a
    daemon thread; `emit(line)` writes a STALL / UNSTALL line (stdout by default)."""

    def __init__(self, nodes, emit=None, report_after_s: float = REPORT_AFTER_S, poll_s: float = POLL_S):
        self.nodes = list(nodes)
        self.emit = emit or self._print
        self.report_after_s, self.poll_s = report_after_s, poll_s
        self._main = threading.main_thread().ident
        self._stop = threading.Event()
        self._reported: set[int] = set()
        self._thread = threading.Thread(target=self._run, name="stall-watch", daemon=True)

    @staticmethod
    def _print(line: str) -> None:
        # one write of the whole line: print() writes the text and the newline apart, and
        # another thread's line could land between them (the node's own lines are written whole too)
        sys.stdout.write(line + "\n")
        sys.stdout.flush()

    def start(self) -> "StallWatch":
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and wait for it, so no line of it follows the node's own last ones."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def check(self, now: float | None = None) -> None:
        """One look at every node (the thread calls it every poll_s)."""
        now = time.perf_counter() if now is None else now
        for node in self.nodes:
            since = node.busy_since
            if since is not None and now - since >= self.report_after_s:
                if node.i not in self._reported:
                    frame = sys._current_frames().get(self._main) if self._main is not None else None
                    law = node.step.cascade.law
                    what = f"law {node.step.law_name!r}" if _in_law(law, frame) else "per-vehicle step"
                    self._reported.add(node.i)
                    self.emit(stall_line(node.i, what, node.busy_t, now - since))
            elif node.i in self._reported:
                self._reported.discard(node.i)
                self.emit("UNSTALL " + json.dumps({"vehicle": node.i}))

    def _run(self) -> None:
        while not self._stop.wait(self.poll_s):
            try:
                self.check()
            except Exception:  # the watch must never take the flight down
                pass
