"""How the fleet starts its nodes: loopback nodes share one address layout, network-facing ones keep
ASLR; lockstep nodes are batch work for the scheduler."""

import os

import pytest

from sil.fleet import Fleet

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


def test_which_binds_count_as_loopback():
    from bridge.netio import is_loopback

    assert is_loopback("127.0.0.1") and is_loopback("127.0.0.5") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("10.0.0.11") and not is_loopback("0.0.0.0") and not is_loopback("uav1.example")


@pytest.mark.flight
def test_a_bind_by_name_flies(tmp_path):
    """`--bind localhost` is a name, not an address: it must not trip the layout choice."""
    from sil import launch

    res = launch.run(duration_s=0.5, bind="localhost", out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0 and res.metrics["flown_s"] > 0.4
