"""Small UDP helpers shared by the nodes: endpoints, sockets, counters."""

from __future__ import annotations

import ipaddress
import socket
import struct
import time
from collections import Counter

RCVBUF_BYTES = 4 * 1024 * 1024  # a leader may run ahead of a follower in lockstep


class EndpointError(ValueError):
    """A HOST:PORT or udpout:HOST:PORT that cannot be used."""


def parse_hostport(text: str, what: str = "address") -> tuple[str, int]:
    """'HOST:PORT' -> (host, port); raises EndpointError naming `what`."""
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise EndpointError(f"{what} must be HOST:PORT, got {text!r}")
    try:
        p = int(port)
    except ValueError:
        raise EndpointError(f"{what}: port must be a number, got {port!r}") from None
    if not 0 <= p <= 65535:
        raise EndpointError(f"{what}: port must be 0..65535, got {p}")
    return host.strip("[]"), p


def parse_gcs(text: str) -> tuple[str, int] | None:
    """'udpout:HOST:PORT' (or 'none') -> (host, port) or None."""
    if text in ("", "none"):
        return None
    if not text.startswith("udpout:"):
        raise EndpointError(f"--gcs takes udpout:HOST:PORT or none, got {text!r}")
    return parse_hostport(text[len("udpout:") :], "--gcs")


def is_loopback(host: str) -> bool:
    """True for an address of this machine's loopback (127.x.y.z, ::1, "localhost").
    Any other name is not resolved (no lookup leaves the machine) and counts as not."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)
_TIMESPEC = struct.Struct("@qq")
TIMESTAMP_CMSG_SPACE = socket.CMSG_SPACE(_TIMESPEC.size)


def now_us() -> int:
    """Unix time in whole microseconds: the stamp of a link's sends and receipts in the nodes'
    reports (integers, which JSON writes and reads several times faster than floats)."""
    return time.time_ns() // 1000


def kernel_rx_time_us(ancdata) -> int:
    """The kernel's receive time (Unix time, whole us) from recvmsg's ancillary data; now if absent.

    A datagram that waited in the buffer while its reader was busy keeps the time it
    arrived, so link latency is the network's, not the reader's.
    """
    for level, kind, data in ancdata:
        if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= _TIMESPEC.size:
            sec, nsec = _TIMESPEC.unpack_from(data)
            return sec * 1_000_000 + nsec // 1000
    return now_us()


def udp_socket(host: str = "127.0.0.1", port: int = 0, kernel_timestamps: bool = False) -> socket.socket:
    """A bound UDP socket with a large receive buffer (and kernel receive timestamps)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    if kernel_timestamps:
        s.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
    try:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
    except OSError:
        pass
    try:
        s.bind((host, port))
    except OSError as exc:
        s.close()
        raise EndpointError(f"cannot bind UDP {host}:{port}: {exc.strerror}") from None
    return s


def set_recv_timeout(sock: socket.socket, timeout_s: float) -> None:
    """Make `sock` blocking with the kernel's receive timeout (SO_RCVTIMEO): a recv then
    costs one syscall, where a Python socket timeout would poll() first every time. A recv
    that times out raises BlockingIOError. timeout_s must be > 0."""
    if not timeout_s > 0:
        raise ValueError(f"a receive timeout must be > 0 s, got {timeout_s}")
    sock.settimeout(None)
    sec = int(timeout_s)
    usec = max(1, int((timeout_s - sec) * 1e6)) if sec == 0 else int((timeout_s - sec) * 1e6)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", sec, usec))


def send(sock: socket.socket, data: bytes, addr: tuple[str, int], faults: Counter | None = None) -> bool:
    """sendto that never raises: an absent listener (ECONNREFUSED) or a full buffer is counted."""
    try:
        sock.sendto(data, addr)
        return True
    except OSError as exc:
        if faults is not None:
            faults[f"send_{exc.__class__.__name__}"] += 1
        return False
