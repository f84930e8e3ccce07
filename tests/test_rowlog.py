"""The nodes' row log (bridge/rowlog.py): every record survives, across chunks, a close and a SIGKILL."""

import signal
import subprocess
import sys
from pathlib import Path

from bridge import trajectory
from bridge.rowlog import CHUNK_BYTES, RowLog

ROTORS = 8


def _record(k: int) -> bytes:
    return trajectory.pack_raw(k / 90, 1 + k % 3, (k, 2.0, 3.0), (0.1, 0.2, 0.3), (0.0, 0.1, 0.2), (1.0, 2.0, 3.0),
                               (0.5,) * ROTORS, 20.9, (1.0, 2.0, float(k)))


def test_a_closed_log_holds_its_records_and_nothing_more(tmp_path):
    n = 3 * CHUNK_BYTES // len(_record(0)) + 7  # across three chunk boundaries
    log = RowLog(tmp_path / "v.rows")
    for k in range(n):
        log.write(_record(k))
    log.close()
    log.close()  # a second close does nothing
    assert (tmp_path / "v.rows").stat().st_size == n * len(_record(0))
    rows = trajectory.read_rows(tmp_path / "v.rows", ROTORS)
    assert len(rows) == n and rows[-1][0] == (n - 1) / 90 and rows[-1][-1] == float(n - 1)


KILLED = """
import os, signal, sys
sys.path.insert(0, {root!r})
from tests.test_rowlog import _record
from bridge.rowlog import RowLog
log = RowLog({path!r})
for k in range({n}):
    log.write(_record(k))
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_killed_writer_leaves_every_record_it_wrote(tmp_path):
    n = CHUNK_BYTES // len(_record(0)) + 100  # into its second chunk, which it never fills
    root = str(Path(__file__).resolve().parents[1])
    p = subprocess.run([sys.executable, "-c", KILLED.format(root=root, path=str(tmp_path / "v.rows"), n=n)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == -signal.SIGKILL, p.stderr
    assert (tmp_path / "v.rows").stat().st_size > n * len(_record(0))  # the zeros of the unfilled chunk
    rows = trajectory.read_rows(tmp_path / "v.rows", ROTORS)
    assert len(rows) == n and [r[0] for r in rows] == [k / 90 for k in range(n)]
