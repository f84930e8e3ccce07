"""MAVLink telemetry logs (.tlog): each record an 8-byte big-endian microsecond Unix
timestamp followed by one raw MAVLink packet, as MAVProxy writes them and mavlogdump.py
and MAVExplorer read them."""

from __future__ import annotations

import heapq
import struct
from pathlib import Path

_TS = struct.Struct(">Q")


class TlogWriter:
    """Appends records. Unbuffered, each write is on disk at once; with `buffer_bytes`, the
    records wait in memory until flush() (or a full buffer, or close()): the owner flushes
    at its own rhythm, so an interrupted flight still leaves a readable log up to then."""

    def __init__(self, path: str | Path, buffer_bytes: int = 0):
        self._fh = open(path, "ab", buffering=buffer_bytes)

    def write(self, t_us: int, packets: bytes | list[bytes]) -> None:
        """One packet, or several stamped t_us, in one write."""
        ts = _TS.pack(t_us)
        if isinstance(packets, (bytes, bytearray)):
            self._fh.write(ts + packets)
        else:
            self._fh.write(b"".join(ts + p for p in packets))

    def flush(self) -> None:
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def _records(path: Path):
    """(timestamp, packet) of a tlog written by TlogWriter; stops at a cut-off last record."""
    data = path.read_bytes()
    off = 0
    while off + 8 + 3 <= len(data):
        (ts,) = _TS.unpack_from(data, off)
        start = off + 8
        magic = data[start]
        if magic == 0xFD:  # MAVLink 2: header 10, payload, crc 2, signature 13 if flagged
            if start + 10 > len(data):
                return
            length = 12 + data[start + 1] + (13 if data[start + 2] & 0x01 else 0)
        elif magic == 0xFE:
            length = 8 + data[start + 1]
        else:
            return
        if start + length > len(data):
            return
        yield ts, data[start : start + length]
        off = start + length


def merge(parts: list[Path], out: Path) -> int:
    """Merge per-node tlogs by timestamp into one; returns the number of records."""
    streams = [((ts, i, pkt) for ts, pkt in _records(p)) for i, p in enumerate(parts) if p.exists()]
    n = 0
    with open(out, "wb") as fh:
        for ts, _, pkt in heapq.merge(*streams):
            fh.write(_TS.pack(ts) + pkt)
            n += 1
    return n
