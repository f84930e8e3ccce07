"""The vehicle-to-vehicle links: the leader's LOCAL_POSITION_NED to its followers over UDP.

`LeaderOut` is the leader's end: each period's sample is logged at once and sent with the
next `publish()` (every period, or a lane's batch in one datagram of packets back to back).
`LeaderIn` is a follower's end: it reads datagrams, checks them (CRC, signing, the sender,
duplicates, samples from the future), passes each through the seeded fault layer
(bridge/faults.py) and delivers what gets through, in order, to `deliver(sample)`.

In lockstep the fault layer's fates depend on (seed, frame) only, so which samples a
period needs is known before they arrive, and only those are waited for. In realtime a
sample is delivered when its (emulated) delay has passed on the wall clock.
"""

from __future__ import annotations

import heapq
import itertools
import socket
import time
from collections import Counter

from bridge import netio
from bridge.faults import LinkFaults
from bridge.simlink import GIVE_UP_S, RETRY_S, LinkTimeout
from controllers import mavlink_io
from controllers.law import Heard

MAX_LEAD_S = 1.0  # realtime: a leader sample this far ahead of our own clock is not believed
LEADER = 1


class LeaderOut:
    """The leader's end of its links to the followers."""

    def __init__(self, sock, mav, followers, faults: Counter, log_packets):
        self.sock, self.mav = sock, mav
        self.followers = [tuple(f) for f in followers]
        self.faults = faults
        self._log = log_packets  # (t, packet) -> None: the node's tlog
        self._unsent: list[tuple[int, bytes]] = []  # (frame, LOCAL_POSITION_NED) not yet sent
        self.stats = {"sent": 0, "peers": len(self.followers), "send_times": {}}

    def position(self, k: int, s) -> None:
        """Frame k's LOCAL_POSITION_NED of state s: logged now, sent with the next publish()."""
        packet = mavlink_io.encode_local_position(self.mav, s.t, s.r, s.v)
        self._unsent.append((k, packet))
        self._log(s.t, packet)

    def publish(self) -> None:
        """Send what is queued to every follower, in one datagram."""
        now = time.time()  # before the first send, so no latency reads negative
        for k, _ in self._unsent:
            self.stats["send_times"][k] = now
        datagram = b"".join(packet for _, packet in self._unsent)  # MAVLink packets back to back
        for addr in self.followers:
            netio.send(self.sock, datagram, addr, self.faults)
        self.stats["sent"] += len(self._unsent)
        self._unsent.clear()


class LeaderIn:
    """A follower's end of the link from the leader."""

    def __init__(self, sock, vehicle: int, rate_hz: float, faults: Counter, link_faults: LinkFaults,
                 deliver, *, lockstep: bool, verifier=None):
        self.sock, self.i, self.rate = sock, vehicle, rate_hz
        self.faults = faults
        self.link_faults = link_faults
        self._faulty = link_faults.spec.active
        self._deliver_to = deliver  # Heard -> bool (False: older than the newest, ignored)
        self.lockstep = lockstep
        self.verifier = verifier
        self.parser = mavlink_io.parser()
        self.bufsize = 4096  # bytes: a datagram of the leader link, at most
        self.own_t = 0.0  # realtime: our own clock, against which a sample from the future is judged
        self._fated = -1  # lockstep: leader frames whose fate is decided
        self._schedule: list = []  # (delivery frame or time, tie, frame, sample)
        self._tie = itertools.count()
        self._buf: dict[int, mavlink_io.LeaderSample] = {}
        self._rcvtimeo: float | None = None
        self.stats = {"received": 0, "delivered": 0, "recv_times": {}}

    # --- datagrams as they physically arrive ----------------------------------------------
    def recv(self, timeout: float | None) -> bool:
        """Read one datagram: wait up to `timeout` s (0: do not wait). False when none came.
        The kernel's own receive timeout on a blocking socket keeps it to one syscall."""
        if timeout:
            if timeout != self._rcvtimeo:
                netio.set_recv_timeout(self.sock, timeout)
                self._rcvtimeo = timeout
            flags = 0
        else:
            flags = socket.MSG_DONTWAIT
        try:
            buf, ancdata, _, addr = self.sock.recvmsg(self.bufsize, netio.TIMESTAMP_CMSG_SPACE, flags)
        except (BlockingIOError, socket.timeout):
            return False
        self.on_datagram(buf, netio.kernel_rx_time(ancdata))
        return True

    def drain(self, timeout: float | None) -> None:
        """Wait up to `timeout` for the first datagram, then take what is queued."""
        if self.recv(timeout):
            while self.recv(0.0):
                pass

    def on_datagram(self, buf: bytes, rx_time: float) -> None:
        """One datagram as it physically arrived (before the fault layer); never raises."""
        if self.verifier is None:
            samples = mavlink_io.fast_local_positions(buf)
            if samples is not None:
                for sample in samples:
                    if sample.system_id != LEADER:
                        self.faults["not_the_leader"] += 1
                    else:
                        self._on_sample(sample, rx_time)
                return
        for msg in mavlink_io.valid_messages(self.parser, buf, self.verifier, self.faults):
            if msg.get_type() != "LOCAL_POSITION_NED":
                self.faults["leader_link_other_message"] += 1
            elif msg.get_srcSystem() != LEADER:
                self.faults["not_the_leader"] += 1
            else:
                self._on_sample(mavlink_io.decode_local_position(msg), rx_time)

    def _on_sample(self, sample: mavlink_io.LeaderSample, rx_time: float) -> None:
        frame = mavlink_io.frame_of(sample.time_boot_ms, self.rate)
        if frame in self.stats["recv_times"]:
            self.faults["leader_duplicate_datagram"] += 1
            return
        self.stats["received"] += 1
        self.stats["recv_times"][frame] = rx_time
        if self.lockstep:
            self._buf[frame] = sample
        elif sample.t_s > self.own_t + MAX_LEAD_S:
            self.faults["leader_sample_future"] += 1
        else:
            now = time.monotonic()
            for delay in self.link_faults.fate(frame, sample.t_s):
                heapq.heappush(self._schedule, (now + delay, next(self._tie), frame, sample))

    def _deliver(self, sample: mavlink_io.LeaderSample) -> None:
        self.stats["delivered"] += 1
        if not self._deliver_to(Heard(sample.system_id, sample.t_s, sample.r, sample.v)):
            self.faults["leader_sample_old"] += 1

    # --- delivery ------------------------------------------------------------------------
    def lockstep_frame(self, k: int) -> None:
        """Deliver every sample the fault layer lets through by frame k."""
        if not self._faulty:  # every sample arrives, at its own frame
            self._fated = k
            self._deliver(self.wait_frame(k))
        while self._fated < k:
            self._fated += 1
            j = self._fated
            for delay in self.link_faults.fate(j, j / self.rate):
                due = self.link_faults.delivery_frame(j, delay)
                heapq.heappush(self._schedule, (due, next(self._tie), j, None))
        while self._schedule and self._schedule[0][0] <= k:
            _, _, j, _ = heapq.heappop(self._schedule)
            self._deliver(self.wait_frame(j))
        if k % 90 == 0:  # prune once a second, not every frame
            for old in [f for f in self._buf if f < k - 100]:
                del self._buf[old]

    def wait_frame(self, j: int) -> mavlink_io.LeaderSample:
        """The leader's sample of frame j, waited for (LinkTimeout after GIVE_UP_S)."""
        if j in self._buf:
            return self._buf[j]
        deadline = time.monotonic() + GIVE_UP_S
        while j not in self._buf:
            self.recv(RETRY_S)  # one datagram at a time: no empty read after the one we need
            if j not in self._buf and time.monotonic() > deadline:
                raise LinkTimeout(f"vehicle {self.i}: no LOCAL_POSITION_NED of frame {j} from the leader "
                                  f"in {GIVE_UP_S:.0f} s")
        return self._buf[j]

    def realtime(self) -> None:
        """Read what has arrived and deliver what is due on the wall clock."""
        self.drain(0.0)
        now = time.monotonic()
        while self._schedule and self._schedule[0][0] <= now:
            _, _, _, sample = heapq.heappop(self._schedule)
            self._deliver(sample)

    @property
    def undelivered(self) -> int:
        return len(self._schedule)
