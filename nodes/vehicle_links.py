"""The vehicle-to-vehicle links: each vehicle's LOCAL_POSITION_NED to the vehicles that hear
it, over UDP (who hears whom is the scenario's topology; the paper's star: the leader to
every follower).

`VehicleOut` is the sending end: each period's sample is logged at once and sent with the
next `publish()` (every period, or a lane's batch in one datagram of packets back to back).
`VehicleIn` is the hearing end: it reads datagrams, checks them (CRC, signing, the sender,
duplicates, samples from the future), passes each through the seeded fault layer of its
link (bridge/faults.py) and delivers what gets through, in order, to `deliver(sample)`.

In lockstep the fault layer's fates depend on (seed, frame) only, so which samples a
period needs is known before they arrive, and only those are waited for. In realtime a
sample is delivered when its (emulated) delay has passed on the wall clock.
"""

from __future__ import annotations

import heapq
import itertools
import socket
import time
from collections import Counter, deque
from typing import Any

from bridge import mavlink_io, netio
from bridge.faults import LinkFaults
from controllers.law import Heard
from nodes.simlink import GIVE_UP_S, RETRY_S, LinkTimeout

_tuple_new = tuple.__new__  # a NamedTuple from its fields' tuple, without its Python-level __new__
MAX_LEAD_S = 1.0  # realtime: a leader sample this far ahead of our own clock is not believed
LEADER = 1


class VehicleOut:
    """A vehicle's end of its links to the vehicles that hear it (the star: the leader's to
    every follower)."""

    def __init__(self, sock, mav, followers, faults: Counter, log_packets):
        self.sock, self.mav = sock, mav
        self.followers = [tuple(f) for f in followers]
        self.faults = faults
        self._log = log_packets  # (t, packet) -> None: the node's tlog
        self._unsent: list[tuple[int, bytes]] = []  # (frame, LOCAL_POSITION_NED) not yet sent
        self._remote = self.followers  # the followers sent to over UDP; local(): the rest in memory
        self._inboxes: list[deque] = []
        self.stats: dict[str, Any] = {"sent": 0, "peers": len(self.followers), "send_us": {}}

    def local(self, inboxes: dict[tuple[str, int], deque]) -> None:
        """Hand the datagrams for the followers in this same process (by their MAVLink
        socket's address) to their inboxes (`VehicleIn.inbox`), the same bytes with the
        time of the hand-over, instead of sending them; every other follower is still sent to."""
        self._inboxes = [inboxes[a] for a in self.followers if a in inboxes]
        self._remote = [a for a in self.followers if a not in inboxes]

    def position(self, k: int, s) -> None:
        """Frame k's LOCAL_POSITION_NED of state s: logged now, sent with the next publish()."""
        packet = mavlink_io.encode_local_position(self.mav, s.t, s.r, s.v)
        self._unsent.append((k, packet))
        self._log(s.t, packet)

    def publish(self) -> None:
        """Send what is queued to every follower, in one datagram."""
        now = netio.now_us()  # before the first send, so no latency reads negative
        for k, _ in self._unsent:
            self.stats["send_us"][k] = now
        datagram = b"".join(packet for _, packet in self._unsent)  # MAVLink packets back to back
        for addr in self._remote:
            netio.send(self.sock, datagram, addr, self.faults)
        for inbox in self._inboxes:
            inbox.append((datagram, now))
        self.stats["sent"] += len(self._unsent)
        self._unsent.clear()


class VehicleIn:
    """A vehicle's end of the links from the vehicles it hears (the topology's).

    In lockstep the sample of frame k of the vehicle it follows is used at frame k (that
    vehicle flies frame k first); a sample of any other vehicle it hears (a mesh) at frame
    k + 1, so that no two vehicles wait for each other within a period."""

    def __init__(
        self,
        sock,
        vehicle: int,
        rate_hz: float,
        faults: Counter,
        link_faults: dict[int, LinkFaults],
        deliver,
        *,
        lockstep: bool,
        follows: int | None,
        verifier=None,
    ):
        self.sock, self.i, self.rate = sock, vehicle, rate_hz
        self.faults = faults
        self.link_faults = link_faults  # by the vehicle heard
        self.hears = tuple(sorted(link_faults))
        self.follows = follows
        self._faulty = {j: lf.spec.active for j, lf in link_faults.items()}
        self._deliver_to = deliver  # Heard -> bool (False: older than the newest, ignored)
        self.lockstep = lockstep
        self.verifier = verifier
        self.parser = mavlink_io.parser()
        self.bufsize = 4096  # bytes: a datagram of a vehicle link, at most
        # (datagram, Unix time us) handed over in memory by the vehicles heard that fly in
        # this same process (VehicleOut.local); what the others send comes to the socket
        self.inbox: deque[tuple[bytes, int]] = deque()
        self.own_t = 0.0  # realtime: our own clock, against which a sample from the future is judged
        self._fated = {j: -1 for j in self.hears}  # lockstep: frames whose fate is decided
        self._schedule: list = []  # (delivery frame or time, tie, sender, frame, sample)
        self._tie = itertools.count()
        self._buf: dict[int, dict[int, mavlink_io.LeaderSample]] = {j: {} for j in self.hears}
        self._rcvtimeo: float | None = None
        # per vehicle heard: counts, each frame's receipt time (us), and the frames delivered
        # to the step (what the fault layer let through: the link's health over time)
        self.stats: dict[int, dict[str, Any]] = {
            j: {"received": 0, "delivered": 0, "recv_us": {}, "delivered_frames": set()} for j in self.hears
        }
        # the paper's case, one vehicle heard and followed on a clean link: its frame k at frame k
        self._only = (
            self.hears[0]
            if len(self.hears) == 1 and follows == self.hears[0] and not self._faulty[self.hears[0]]
            else None
        )

    def lag(self, j: int) -> int:
        """Frames between a sample of vehicle j and the frame that uses it (lockstep)."""
        return 0 if j == self.follows else 1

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
        self.on_datagram(buf, netio.kernel_rx_time_us(ancdata))
        return True

    def drain(self, timeout: float | None) -> None:
        """Wait up to `timeout` for the first datagram, then take what is queued."""
        if self.recv(timeout):
            while self.recv(0.0):
                pass

    def on_datagram(self, buf: bytes, rx_us: int) -> None:
        """One datagram as it physically arrived (Unix time rx_us, whole us), before the fault
        layer; never raises."""
        if self.verifier is None:
            samples = mavlink_io.fast_local_positions(buf)
            if samples is not None:
                for sample in samples:
                    if sample.system_id not in self._buf:
                        self.faults["not_a_heard_vehicle"] += 1
                    else:
                        self._on_sample(sample, rx_us)
                return
        for msg in mavlink_io.valid_messages(self.parser, buf, self.verifier, self.faults):
            if msg.get_type() != "LOCAL_POSITION_NED":
                self.faults["vehicle_link_other_message"] += 1
            elif msg.get_srcSystem() not in self._buf:
                self.faults["not_a_heard_vehicle"] += 1
            else:
                self._on_sample(mavlink_io.decode_local_position(msg), rx_us)

    def _on_sample(self, sample: mavlink_io.LeaderSample, rx_us: int) -> None:
        j = sample.system_id
        frame = mavlink_io.frame_of(sample.time_boot_ms, self.rate)
        stats = self.stats[j]
        if frame in stats["recv_us"]:
            self.faults["vehicle_duplicate_datagram"] += 1
            return
        stats["received"] += 1
        stats["recv_us"][frame] = rx_us
        if self.lockstep:
            self._buf[j][frame] = sample
        elif sample.t_s > self.own_t + MAX_LEAD_S:
            self.faults["vehicle_sample_future"] += 1
        else:
            now = time.monotonic()
            for delay in self.link_faults[j].fate(frame, sample.t_s):
                heapq.heappush(self._schedule, (now + delay, next(self._tie), j, frame, sample))

    def _deliver(self, sample: mavlink_io.LeaderSample, frame: int | None = None) -> None:
        """Hand `sample` (of `frame`, when the caller knows it) to the step."""
        stats = self.stats[sample.system_id]
        stats["delivered"] += 1
        stats["delivered_frames"].add(mavlink_io.frame_of(sample.time_boot_ms, self.rate) if frame is None else frame)
        if not self._deliver_to(
            _tuple_new(Heard, (sample.system_id, sample.time_boot_ms / 1000.0, sample.r, sample.v))
        ):
            self.faults["vehicle_sample_old"] += 1

    # --- delivery ------------------------------------------------------------------------
    def lockstep_frame(self, k: int) -> None:
        """Deliver every sample the fault layer lets through by frame k."""
        if self._only is not None:
            self._deliver(self.wait_frame(self._only, k), k)
            if k % 90 == 0:
                self._prune(k)
            return
        for j in self.hears:
            lag = self.lag(j)
            if not self._faulty[j]:  # every sample arrives, `lag` frames later
                if k - lag >= 0:
                    self._fated[j] = k - lag
                    self._deliver(self.wait_frame(j, k - lag), k - lag)
                continue
            lf = self.link_faults[j]
            while self._fated[j] < k - lag:
                self._fated[j] += 1
                f = self._fated[j]
                for delay in lf.fate(f, f / self.rate):
                    heapq.heappush(self._schedule, (lf.delivery_frame(f, delay) + lag, next(self._tie), j, f, None))
        while self._schedule and self._schedule[0][0] <= k:
            _, _, j, f, _ = heapq.heappop(self._schedule)
            self._deliver(self.wait_frame(j, f), f)
        if k % 90 == 0:
            self._prune(k)

    def _prune(self, k: int) -> None:
        """Forget samples over 100 frames old (once a second, not every frame)."""
        for buf in self._buf.values():
            for old in [f for f in buf if f < k - 100]:
                del buf[old]

    def wait_frame(self, j: int, f: int) -> mavlink_io.LeaderSample:
        """Vehicle j's sample of frame f, waited for (LinkTimeout after GIVE_UP_S)."""
        buf = self._buf[j]
        if f in buf:
            return buf[f]
        deadline = time.monotonic() + GIVE_UP_S
        while f not in buf:
            self.recv(RETRY_S)  # one datagram at a time: no empty read after the one we need
            if f not in buf and time.monotonic() > deadline:
                who = "the leader" if j == LEADER else f"vehicle {j}"
                raise LinkTimeout(
                    f"vehicle {self.i}: no LOCAL_POSITION_NED of frame {f} from {who} in {GIVE_UP_S:.0f} s"
                )
        return buf[f]

    def wait_batch(self, end: int) -> None:
        """Lanes: every sample the frames up to `end` will need is here."""
        for j in self.hears:
            if end - self.lag(j) >= 0:
                self.wait_frame(j, end - self.lag(j))

    def finish(self, last: int) -> None:
        """Lockstep, after the last frame: read every sample still on its way (those the fault
        layer dropped, which nothing waited for, and a mesh's last), so that what each link
        counts as received does not depend on how fast the machine ran."""
        for j in self.hears:
            seen = self.stats[j]["recv_us"]
            for f in range(last + 1):
                if f in seen:
                    continue
                deadline = time.monotonic() + GIVE_UP_S
                while f not in seen:
                    if not self.recv(RETRY_S) and time.monotonic() > deadline:
                        raise LinkTimeout(f"vehicle {self.i}: frame {f} of vehicle {j} never came")

    def read_inbox(self) -> None:
        """Take what the vehicles heard in this same process handed over (VehicleOut.local),
        as recv() takes a datagram from the socket."""
        inbox = self.inbox
        while inbox:
            buf, rx_us = inbox.popleft()
            self.on_datagram(buf, rx_us)

    def realtime(self, sockets: bool = True) -> None:
        """Read what has arrived (the inbox, then the socket; `sockets` False: the inbox only)
        and deliver what is due on the wall clock."""
        self.read_inbox()
        if sockets:
            self.drain(0.0)
        now = time.monotonic()
        while self._schedule and self._schedule[0][0] <= now:
            _, _, _, _, sample = heapq.heappop(self._schedule)
            self._deliver(sample)

    @property
    def undelivered(self) -> int:
        return len(self._schedule)
