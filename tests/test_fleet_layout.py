"""How the fleet starts its nodes: loopback nodes share one address layout, network-facing ones keep
ASLR; lockstep nodes are batch work for the scheduler."""

import os

from bridge.fleet import Fleet

ADDR_NO_RANDOMIZE = 0x0040000


def _personality(pid: int) -> int:
    with open(f"/proc/{pid}/personality") as fh:
        return int(fh.read(), 16)


def test_same_layout_only_where_asked(tmp_path):
    fleet = Fleet(tmp_path)
    try:
        # `python -m code` waits on its stdin pipe: alive until the fleet stops it
        local = fleet.start("sim 1", "code", [], same_layout=True, batch=True)
        facing = fleet.start("sim 2", "code", [])
        assert _personality(local.proc.pid) & ADDR_NO_RANDOMIZE
        assert not _personality(facing.proc.pid) & ADDR_NO_RANDOMIZE
        assert os.sched_getscheduler(local.proc.pid) == os.SCHED_BATCH
        assert os.sched_getscheduler(facing.proc.pid) == os.SCHED_OTHER
    finally:
        fleet.stop()
    assert local.proc.returncode is not None and facing.proc.returncode is not None
