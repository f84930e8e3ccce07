"""A node's row log: fixed-size binary records appended through a shared memory map.

A record copied into a MAP_SHARED mapping is in the kernel's page cache at once, as a
write() would have put it there, so a node killed mid-flight (SIGKILL included) leaves
every record it made; but appending costs a memory copy instead of a system call each
control period. The file grows in chunks ahead of the records, so a killed node's file ends
in zeros after its last record: readers stop at the first record whose vehicle field is
zero (bridge/trajectory.py's read_rows; vehicles are numbered from 1). A closed log is cut
to its records. The chunks are allocated on disk before they are mapped (posix_fallocate),
so a full disk is an OSError from write(), as before, not a SIGBUS from the copy.
"""

from __future__ import annotations

import mmap
import os
from pathlib import Path

CHUNK_BYTES = 1 << 18  # about 1,100 records of an octocopter: a 20 s flight grows twice


class RowLog:
    def __init__(self, path: str | Path):
        self._fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o644)
        self._size = CHUNK_BYTES
        os.posix_fallocate(self._fd, 0, self._size)
        self._map = mmap.mmap(self._fd, self._size)
        self._end = 0

    def write(self, record: bytes) -> None:
        end = self._end + len(record)
        if end > self._size:
            grow = max(CHUNK_BYTES, len(record))
            os.posix_fallocate(self._fd, self._size, grow)
            self._size += grow
            self._map.resize(self._size)
        self._map[self._end:end] = record
        self._end = end

    def close(self) -> None:
        if self._map is None:
            return
        self._map.close()
        self._map = None
        os.ftruncate(self._fd, self._end)
        os.close(self._fd)
