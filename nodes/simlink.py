"""The client side of the X-Plane link to one sim node: subscribe, send frames, get states.

Used by the controller node and by the identification tool. In lockstep, `state_for(k)`
waits for the state of frame k, sending the last frame again (the sim answers a repeat
without stepping) when the link is silent, and raises LinkTimeout naming the sim node
when it stays silent.
"""

from __future__ import annotations

import socket
import time
from collections import Counter, deque
from typing import Any, Callable

from bridge import netio, xplane

RETRY_S = 0.05  # wall time before a lockstep frame is sent again (a loopback round trip is 0.1 ms)
GIVE_UP_S = 10.0  # wall time without an answer before the link is declared dead


class LinkTimeout(RuntimeError):
    """A peer stopped answering; the message names the link and the frame."""


class SimLink:
    def __init__(
        self,
        sock: socket.socket,
        sim_addr: tuple[str, int],
        rate_hz: float,
        *,
        who: str = "client",
        faults: Counter | None = None,
        link_faults=None,
    ):
        self.sock, self.rate, self.who = sock, rate_hz, who
        self.sim: tuple[str, int] = (str(sim_addr[0]), int(sim_addr[1]))
        self.link_faults = link_faults if link_faults is not None and link_faults.spec.active else None
        self._rcvtimeo: float | None = None
        self.faults = faults if faults is not None else Counter()
        self.stats: dict[str, Any] = {"sent": 0, "received": 0, "retries": 0, "send_us": {}, "recv_us": {}}
        self.timing = {"wait": 0.0, "decode": 0.0, "send": 0.0}
        self._last_frame: bytes | None = None
        self.serve: Callable[..., None] | None = (
            None  # () -> None: lets a sim in this same process take what was sent (a pack)
        )
        # a sim in this same process (a pack): (what it sent us, its inbox, our address); see local()
        self._local: tuple[deque[bytes], deque[tuple[bytes, tuple[str, int]]], tuple[str, int]] | None = None

    def local(self, sim: Any, own_addr: tuple[str, int]) -> None:
        """Talk to `sim`, a nodes.simnode.SimNode in this same process, by handing each other
        the same X-Plane datagrams in memory instead of through the sockets (a sendto and a
        recvfrom saved each way a period). Not with faults on this link: those act on the sockets' way."""
        if self.link_faults is not None or sim.link_faults is not None:
            return
        self._local = (sim.local_client(own_addr), sim.inbox, own_addr)

    def subscribe(self) -> None:
        """DSEL: ask the sim to stream its state records here (it answers with its state at once)."""
        netio.send(self.sock, xplane.encode_dsel(), self.sim, self.faults)

    def recv(self, timeout: float) -> xplane.SimState | None:
        """The next valid state packet from the sim within `timeout` s (0: only one already
        queued), or None."""
        flags = 0
        if not timeout:
            flags = socket.MSG_DONTWAIT
        elif timeout != self._rcvtimeo:
            netio.set_recv_timeout(self.sock, timeout)
            self._rcvtimeo = timeout
        t0 = time.perf_counter()
        if self._local is not None and self._local[0]:
            buf, addr = self._local[0].popleft(), self.sim
        else:
            try:
                buf, addr = self.sock.recvfrom(4096, flags)
            except (socket.timeout, BlockingIOError):
                self.timing["wait"] += time.perf_counter() - t0
                return None
        t1 = time.perf_counter()
        self.timing["wait"] += t1 - t0
        if addr != self.sim:
            self.faults["state_from_stranger"] += 1
            return None
        try:
            s = xplane.decode_state(buf)
        except xplane.XPlaneDecodeError as exc:
            self.faults[exc.kind] += 1
            return None
        finally:
            self.timing["decode"] += time.perf_counter() - t1
        if self.link_faults is not None and not self.link_faults.fate_of_copy(xplane.frame_index(s.t, self.rate), s.t):
            return None
        return s

    def recv_local(self) -> xplane.SimState | None:
        """The next state a sim in this same process handed over (local()), or None: no
        socket read (a realtime pack reads the socket, where only strangers write, every few ticks)."""
        if self._local is None or not self._local[0]:
            return None
        return self.recv(0.0)

    def received(self, k: int) -> None:
        self.stats["received"] += 1
        self.stats["recv_us"][k] = netio.now_us()

    def state_for(self, k: int) -> xplane.SimState:
        """Lockstep: the sim's state at frame k, asking again (never stepping twice) on silence.
        With `serve` set (a pack's sim, flown in this same loop: sil/pack.py) an answer not
        already queued will not come by waiting: the frame is sent again at once and the sim
        served."""
        deadline = None  # from the first silence: a state already there costs no clock read
        while True:
            s = self.recv(0.0 if self.serve is not None else RETRY_S)
            if s is not None:
                if xplane.frame_index(s.t, self.rate) == k:
                    self.received(k)
                    return s
                self.faults["stale_state"] += 1  # the answer to an older, repeated frame
                continue
            if deadline is None:
                deadline = time.monotonic() + GIVE_UP_S
            elif time.monotonic() > deadline:
                raise LinkTimeout(
                    f"{self.who}: no state for frame {k} from sim node {self.sim[0]}:{self.sim[1]} in {GIVE_UP_S:.0f} s"
                )
            self.stats["retries"] += 1
            if self._last_frame is None:
                self.subscribe()
            else:
                netio.send(self.sock, self._last_frame, self.sim, self.faults)
            if self.serve is not None:
                self.serve()

    def send_throttles(self, k: int, throttles) -> None:
        """Throttle frame k (the throttles computed from the state of frame k)."""
        t0 = time.perf_counter()
        packet = xplane.encode_throttles(throttles, k / self.rate)
        self._last_frame = packet
        self.stats["send_us"][k] = netio.now_us()
        if self._local is not None:
            self._local[1].append((packet, self._local[2]))
        else:
            netio.send(self.sock, packet, self.sim, self.faults)
        self.stats["sent"] += 1
        self.timing["send"] += time.perf_counter() - t0
