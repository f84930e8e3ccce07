"""The controller node's ground-station socket: requests in, replies and telemetry out.

What to send and how to answer is controllers/gcs.py's (pure); this is the socket's side:
polling without blocking the control loop, sending, and logging what goes out to the tlog.
"""

from __future__ import annotations

import socket
from collections import Counter

from bridge import netio
from controllers import mavlink_io
from controllers.gcs import GroundStationLink


class GcsPort:
    def __init__(self, sock, addr, link: GroundStationLink, faults: Counter, log_packets, verifier=None):
        self.sock, self.addr, self.link = sock, addr, link
        self.faults = faults
        self._log = log_packets  # (t, packet or packets) -> None: the node's tlog
        self.verifier = verifier
        self.parser = mavlink_io.parser()
        self.stats = {"sent": 0, "received": 0}

    def poll(self) -> None:
        """Answer every request that has arrived; never waits."""
        if self.sock is None:
            return
        while True:
            try:
                buf, addr = self.sock.recvfrom(4096, socket.MSG_DONTWAIT)
            except (BlockingIOError, ConnectionRefusedError):
                return
            except OSError:
                self.faults["gcs_socket_error"] += 1
                return
            for msg in mavlink_io.valid_messages(self.parser, buf, self.verifier, self.faults):
                self.stats["received"] += 1
                for reply in self.link.handle(msg):
                    self._send(reply, addr)

    def _send(self, packet: bytes, addr) -> None:
        if addr is not None and self.sock is not None:
            if netio.send(self.sock, packet, addr, self.faults):
                self.stats["sent"] += 1

    def telemetry(self, k: int, s, t: float) -> None:
        """The messages due at frame k: logged, and streamed to the ground station."""
        packets = self.link.telemetry(k, s)
        if packets:
            self._log(t, packets)
            for packet in packets:
                self._send(packet, self.addr)

    def statustext(self, t: float, severity: int, text: str) -> None:
        mav = self.link.mav
        packet = mavlink_io.pack(mav, mav.statustext_encode(severity, text.encode()))
        self._log(t, packet)
        self._send(packet, self.addr)
