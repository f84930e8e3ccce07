"""The controller node's ground-station sockets: requests in, replies and telemetry out.

What to send and how to answer is nodes/gcs.py's (pure); this is the sockets' side:
polling without blocking the control loop, sending, and logging what goes out to the tlog.
A node has up to two endpoints, each a socket of its own: the ground-station stream that
every vehicle sends to (14550), and the vehicle's API port (14540 + i - 1, as PX4 SITL's).
Telemetry goes to both; a reply goes back to whoever asked, on the socket it came in on.
"""

from __future__ import annotations

import socket
from collections import Counter

from bridge import mavlink_io, netio
from nodes.gcs import GroundStationLink

MAX_DATAGRAMS_PER_POLL = 64  # a flood waits in the kernel (and overflows there), not in the control loop


class GcsPort:
    def __init__(
        self, endpoints, link: GroundStationLink, faults: Counter, log_packets, verifier=None, recording: bool = True
    ):
        """`recording`: what goes out is logged (log_packets writes a tlog); with no endpoint and
        no recording, nobody would read telemetry, and none is made."""
        self.endpoints = [(sock, tuple(addr)) for sock, addr in endpoints if sock is not None and addr is not None]
        self.unheard = not self.endpoints and not recording
        self.link = link
        self.faults = faults
        self._log = log_packets  # (t, packet or packets) -> None: the node's tlog
        self.verifier = verifier
        self.parser = mavlink_io.parser()
        self.stats = {"sent": 0, "received": 0}

    def poll(self) -> None:
        """Answer the requests that have arrived (at most MAX_DATAGRAMS_PER_POLL per socket); never waits."""
        for sock, _ in self.endpoints:
            for _ in range(MAX_DATAGRAMS_PER_POLL):
                try:
                    buf, addr = sock.recvfrom(4096, socket.MSG_DONTWAIT)
                except (BlockingIOError, ConnectionRefusedError):
                    break
                except OSError:
                    self.faults["gcs_socket_error"] += 1
                    break
                for msg in mavlink_io.valid_messages(self.parser, buf, self.verifier, self.faults):
                    self.stats["received"] += 1
                    replies = self.link.handle(msg)
                    if replies:
                        self._log(self.link.now, replies)
                        for reply in replies:
                            self._send(sock, reply, addr)

    def _send(self, sock, packet: bytes, addr, messages: int = 1) -> None:
        if netio.send(sock, packet, addr, self.faults):
            self.stats["sent"] += messages

    def telemetry(self, k: int, s, t: float) -> None:
        """The messages due at frame k: logged, and streamed to every endpoint in one datagram
        (MAVLink packets back to back, as every MAVLink UDP reader takes them): a system call
        per endpoint and frame instead of one per message, which a fleet of 60 on two CPUs
        needs (the 4-5 messages due together, every 9th frame, came as a burst)."""
        if self.unheard:
            self.link.observe(s, t)
            return
        packets = self.link.telemetry(k, s, t)
        if packets:
            self._log(t, packets)
            datagram = packets[0] if len(packets) == 1 else b"".join(packets)
            for sock, addr in self.endpoints:
                self._send(sock, datagram, addr, len(packets))

    def statustext(self, t: float, severity: int, text: str) -> None:
        if self.unheard:
            return
        packets = self.link.text(severity, text)
        self._log(t, packets)
        for sock, addr in self.endpoints:
            for packet in packets:
                self._send(sock, packet, addr)
