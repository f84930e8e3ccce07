"""sil/aside.py: a call run in a forked child while the launcher goes on.

The forking cases run in a fresh interpreter: this test process may hold threads that
earlier tests left (a Dask client's offload thread), and with another thread running
aside.start() rightly runs the call in its own process instead."""

import json
import os
import subprocess
import sys
import textwrap
import threading

import pytest

from sil import aside

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="children are forked on Linux only")


def _fresh(code: str) -> str:
    """Run `code` in a fresh interpreter (sil importable); its stdout."""
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120, cwd=os.getcwd()
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


@linux_only
def test_the_call_runs_in_a_child_and_its_files_are_there_once_waited_for(tmp_path):
    out = _fresh(
        f"""
        import os, pathlib
        from sil import aside
        assert aside.can_fork()
        path = pathlib.Path({str(tmp_path / "pid.txt")!r})
        job = aside.start(lambda: path.write_text(str(os.getpid())), "writing pid.txt")
        job.wait()
        print(os.getpid(), path.read_text())
        job.wait()  # a second wait has nothing to wait for
        job.stop()
        """
    )
    parent, child = out.split()
    assert parent != child  # written by another process


@linux_only
def test_a_failing_call_names_the_work_and_the_childs_error():
    out = _fresh(
        """
        from sil import aside
        def fail():
            raise ValueError("no such column: T9")
        job = aside.start(fail, "drawing time_response.png")
        try:
            job.wait()
        except aside.AsideError as exc:
            assert isinstance(exc, RuntimeError)
            print(str(exc).splitlines()[0])
        """
    )
    assert out.strip() == "drawing time_response.png failed: ValueError: no such column: T9"


@linux_only
def test_stop_kills_and_reaps_a_child_that_still_runs():
    out = _fresh(
        """
        import os, threading
        from sil import aside
        gate = threading.Event()  # never set in the child: it waits until killed
        job = aside.start(gate.wait, "waiting for ever")
        pid = job._pid
        job.stop()
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            print("reaped")
        job.wait()  # nothing left to wait for
        """
    )
    assert out.strip() == "reaped"


def _fail():
    raise ValueError("no such column: T9")


def test_with_another_thread_running_the_call_runs_here_and_raises_here(tmp_path):
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not aside.can_fork()
        out = tmp_path / "pid.txt"
        aside.start(lambda: out.write_text(str(os.getpid())), "writing pid.txt").wait()
        assert int(out.read_text()) == os.getpid()
        with pytest.raises(aside.AsideError, match=r"^drawing failed: ValueError: no such column: T9$") as got:
            aside.start(_fail, "drawing")
        assert isinstance(got.value.__cause__, ValueError)
    finally:
        stop.set()
        other.join()


@linux_only
@pytest.mark.flight
def test_the_launcher_draws_its_figures_in_two_children(tmp_path):
    """launch.run in a process of its own (no other thread): the figures are drawn by two
    other processes, each its share of them, and all of them are in the run folder."""
    out = _fresh(
        f"""
        import os
        from sil import launch, plots
        drawn = []
        original = plots.run_folder
        def run_folder(run, traj=None, *args, only=plots.FIGURES, **kwargs):
            original(run, traj, *args, only=only, **kwargs)
            with open({str(tmp_path / "who.txt")!r}, "a") as fh:
                fh.write(f"{{os.getpid()}} {{','.join(only)}}\\n")
        plots.run_folder = run_folder
        res = launch.run(duration_s=2.0, out={str(tmp_path / "run")!r}, rrd=False, tlog=False)
        assert res.returncode == 0, res.error
        print(os.getpid())
        """
    )
    launcher = out.split()[-1]
    who = dict(line.split(" ", 1) for line in (tmp_path / "who.txt").read_text().splitlines())
    assert len(who) == 2 and launcher not in who
    assert sorted(who.values()) == ["time_response.png", "xy.png,formation_error.png,estimate_xy.png"]
    for name in ("time_response.png", "xy.png", "formation_error.png"):
        assert (tmp_path / "run" / name).stat().st_size > 1000


@linux_only
@pytest.mark.flight
def test_the_figures_children_fork_with_matplotlib_loaded_and_no_backend_chosen(tmp_path):
    """While its fork server starts (warm_start, as the command line flies), the launcher imports matplotlib's backend-neutral modules
    in a thread, so that each figure's child need not: by each fork that thread has ended,
    and the launcher itself has chosen no backend (pyplot is the children's)."""
    out = _fresh(
        f"""
        import json, sys, threading
        from sil import aside, launch
        seen, original = [], aside.start
        def start(call, what):
            mods = sys.modules
            seen.append([what, "matplotlib.backends.backend_agg" in mods, "matplotlib.pyplot" in mods,
                         threading.active_count()])
            return original(call, what)
        aside.start = start
        res = launch.run(duration_s=1.0, out={str(tmp_path / "run")!r}, rrd=False, tlog=False, warm_start=True)
        assert res.returncode == 0, res.error
        print(json.dumps(seen))
        """
    )
    seen = json.loads(out.splitlines()[-1])
    assert [s[0] for s in seen] == ["drawing time_response.png", "drawing xy.png, formation_error.png, estimate_xy.png"]
    assert all(s[1:] == [True, False, 1] for s in seen), seen
    assert (tmp_path / "run" / "time_response.png").stat().st_size > 1000
