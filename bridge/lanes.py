"""Lanes: how a lockstep fleet on one host shares its CPUs.

Left to the kernel, the 2N processes of a lockstep fleet interleave one control period at
a time, so every period of every vehicle starts with cold caches: at 30 vehicles on two
CPUs a period cost twice what it costs alone. Lanes give each vehicle its CPU's caches
for a batch of periods instead:

- every vehicle belongs to one lane, one lane per CPU the launcher may use; both of a
  vehicle's processes are pinned to the lane's CPU (so their ping-pong never crosses
  CPUs either);
- in a lane one vehicle at a time flies a batch of `batch` periods, then passes the turn
  (a byte in a pipe: whoever reads it holds the turn);
- the leader publishes the positions of a batch when the batch is flown (in lockstep a
  sample's fate and use depend on its frame, never on its arrival time), and it starts
  batch n only after every follower has flown batch n - 2 (each reports its batches on a
  pipe the leader reads), so no follower's socket ever queues more than two batches.

The flight itself is the same to the last bit with or without lanes: only the order in
which the processes use the CPUs changes. Launcher side: `Lanes`. Node side: `Member`
(from the `lane` entry of the GO line that `Lanes.go` writes), with its `Turn` and
`BatchReports`.
"""

from __future__ import annotations

import os
import select
import struct
from dataclasses import dataclass

BATCH = 64  # control periods a vehicle flies per turn; two batches of samples fit any socket queue
AHEAD = 2  # batches the leader may run ahead of its slowest follower
_REPORT = struct.Struct("<II")  # (vehicle, batch): 8 bytes, so a write is atomic (PIPE_BUF >= 512)


class LaneError(RuntimeError):
    """A lane's peer went silent or away; the message names it."""


def usable_cpus() -> list[int]:
    """The CPUs this process may run on, in order."""
    try:
        return sorted(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return list(range(os.cpu_count() or 1))


class Lanes:
    """The launcher's side: a lane per CPU, and the pipes the controllers share."""

    def __init__(self, vehicles: int, cpus: list[int] | None = None, batch: int = BATCH):
        if vehicles < 1:
            raise ValueError(f"a fleet has at least one vehicle, got {vehicles}")
        if batch < 1:
            raise ValueError(f"a batch is at least one control period, got {batch}")
        self.cpus = list(cpus) if cpus is not None else usable_cpus()
        if not self.cpus:
            raise ValueError("lanes need at least one CPU")
        self.cpus = self.cpus[:vehicles]  # no lane without a vehicle
        self.vehicles, self.batch = vehicles, batch
        self._turns: list[tuple[int, int]] = []
        try:
            for _ in self.cpus:
                r, w = os.pipe()
                self._turns.append((r, w))
                os.write(w, b"\x01")  # the lane's one turn
            self._reports: tuple[int, ...] = os.pipe()
        except OSError:
            self.close()
            raise

    def lane_of(self, vehicle: int) -> int:
        return (vehicle - 1) % len(self.cpus)

    def cpu_of(self, vehicle: int) -> int:
        return self.cpus[self.lane_of(vehicle)]

    def fds_of(self, vehicle: int) -> tuple[int, ...]:
        """The descriptors vehicle's controller inherits: its lane's turn pipe, and the
        report pipe's read end (leader) or write end (followers)."""
        r, w = self._turns[self.lane_of(vehicle)]
        return r, w, self._reports[0] if vehicle == 1 else self._reports[1]

    def go(self, vehicle: int) -> dict:
        """The `lane` entry of vehicle's GO line."""
        r, w, report = self.fds_of(vehicle)
        return {
            "turn": [r, w],
            "reports": report,
            "batch": self.batch,
            "vehicles": self.vehicles,
            "lane_size": sum(1 for v in range(1, self.vehicles + 1) if self.lane_of(v) == self.lane_of(vehicle)),
        }

    def close(self) -> None:
        """Close the launcher's copies (once every controller has its own): a vehicle that
        dies then shows as an end of file to those waiting on it."""
        for fd in [x for pair in self._turns for x in pair] + list(getattr(self, "_reports", ())):
            try:
                os.close(fd)
            except OSError:
                pass
        self._turns, self._reports = [], ()


class Turn:
    """A controller's turn in its lane."""

    def __init__(self, read_fd: int, write_fd: int, *, timeout_s: float, who: str):
        self.r, self.w, self.timeout_s, self.who = read_fd, write_fd, timeout_s, who

    def take(self) -> None:
        ready, _, _ = select.select([self.r], [], [], self.timeout_s)
        if not ready:
            raise LaneError(f"{self.who}: no turn in its lane for {self.timeout_s:.0f} s")
        if os.read(self.r, 1) != b"\x01":
            raise LaneError(f"{self.who}: its lane's turn pipe closed (every other vehicle of the lane is gone)")

    def give(self) -> None:
        os.write(self.w, b"\x01")


class BatchReports:
    """Followers report each batch they have flown; the leader waits on the slowest."""

    def __init__(self, fd: int, *, timeout_s: float, who: str):
        self.fd, self.timeout_s, self.who = fd, timeout_s, who
        self.done: dict[int, int] = {}  # follower -> batches flown
        self._buf = b""

    def report(self, vehicle: int, batch: int) -> None:
        """Follower: batch `batch` (0 first) is flown."""
        try:
            os.write(self.fd, _REPORT.pack(vehicle, batch))
        except BrokenPipeError:
            pass  # the leader has flown its last batch and gone: nobody waits for this report

    def wait(self, followers: list[int], batches: int) -> None:
        """Leader: until each of `followers` has flown `batches` batches."""
        while any(self.done.get(v, 0) < batches for v in followers):
            ready, _, _ = select.select([self.fd], [], [], self.timeout_s)
            if not ready:
                late = [v for v in followers if self.done.get(v, 0) < batches]
                raise LaneError(
                    f"{self.who}: vehicle(s) {late} did not fly batch {batches - 1} in {self.timeout_s:.0f} s"
                )
            chunk = os.read(self.fd, 4096)
            if not chunk:
                raise LaneError(f"{self.who}: every follower closed its batch reports")
            self._buf += chunk
            n = len(self._buf) // _REPORT.size * _REPORT.size
            for vehicle, batch in _REPORT.iter_unpack(self._buf[:n]):
                self.done[vehicle] = max(self.done.get(vehicle, 0), batch + 1)
            self._buf = self._buf[n:]


@dataclass
class Member:
    """A controller's place in its lane."""

    turn: Turn
    reports: BatchReports
    batch: int  # control periods per turn
    followers: list[int]  # the leader's: the vehicles whose batch reports it waits on

    @classmethod
    def from_go(cls, vehicle: int, go: dict, give_up_s: float) -> Member:
        """From the `lane` entry of the launcher's GO line (descriptors this process inherited);
        a peer silent for give_up_s per vehicle of the lane is a LaneError."""
        wait_s = give_up_s * (go["lane_size"] + 1)  # a whole lane may fly its batches first
        who = f"vehicle {vehicle}"
        return cls(
            Turn(*go["turn"], timeout_s=wait_s, who=who),
            BatchReports(go["reports"], timeout_s=wait_s, who=who),
            int(go["batch"]),
            list(range(2, go["vehicles"] + 1)) if vehicle == 1 else [],
        )
