"""sil/aside.py: a call run in a forked child while the launcher goes on."""

import os
import sys
import threading

import pytest

from sil import aside


def _forks():
    """The launcher's host forks (Linux); a thread left running by an earlier test would make it
    draw in its own process instead, which is a leak to be named, not skipped."""
    if not sys.platform.startswith("linux"):
        pytest.skip("children are forked on Linux only")
    assert aside.can_fork(), [t.name for t in threading.enumerate()]


def _write(path, text):
    path.write_text(text)


def _fail():
    raise ValueError("no such column: T9")


def test_the_call_runs_in_a_child_and_its_files_are_there_once_waited_for(tmp_path):
    _forks()
    out = tmp_path / "pid.txt"
    job = aside.start(lambda: _write(out, str(os.getpid())), "writing pid.txt")
    job.wait()
    assert int(out.read_text()) != os.getpid()  # written by another process
    job.wait()  # a second wait has nothing to wait for
    job.stop()


def test_a_failing_call_names_the_work_and_the_childs_error():
    _forks()
    job = aside.start(_fail, "drawing time_response.png")
    with pytest.raises(aside.AsideError, match=r"^drawing time_response.png failed: ValueError: no such column: T9\n"):
        job.wait()
    with pytest.raises(RuntimeError):  # AsideError is a RuntimeError
        aside.start(_fail, "again").wait()


def test_stop_kills_and_reaps_a_child_that_still_runs():
    _forks()
    gate = threading.Event()  # never set in the child: it waits until killed
    job = aside.start(lambda: gate.wait(), "waiting for ever")
    pid = job._pid
    job.stop()
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, 0)  # reaped already: no such child
    job.wait()  # nothing left to wait for


def test_with_another_thread_running_the_call_runs_here_and_raises_here(tmp_path):
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not aside.can_fork()
        out = tmp_path / "pid.txt"
        aside.start(lambda: _write(out, str(os.getpid())), "writing pid.txt").wait()
        assert int(out.read_text()) == os.getpid()
        with pytest.raises(ValueError, match="T9"):
            aside.start(_fail, "drawing")
    finally:
        stop.set()
        other.join()
