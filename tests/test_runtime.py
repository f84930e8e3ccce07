import gc
import weakref

from bridge import runtime


class _Node:
    pass


def test_start_flight_freezes_what_exists_and_still_collects_new_cycles():
    before = _Node()
    try:
        runtime.start_flight()
        assert gc.get_freeze_count() > 0
        assert not any(o is before for o in gc.get_objects())  # out of the collector's generations
        cycle = _Node()
        cycle.me = cycle
        gone = weakref.ref(cycle)
        del cycle
        gc.collect()
        assert gone() is None  # a cycle made in the flight loop is still collected
    finally:
        gc.unfreeze()
    assert any(o is before for o in gc.get_objects())


def test_end_flight_gives_way_to_the_nodes_still_flying():
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", "import os; from bridge import runtime; runtime.end_flight(); print(os.nice(0))"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout
    assert int(out) == 19  # a process at nice 19 runs only when the flying ones leave the CPU free
