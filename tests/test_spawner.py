"""The fork server: warm nodes that behave as `python -m module` would, and flights that are the same."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from sil import launch
from sil.spawner import Spawner
from tests.conftest import children_of


@pytest.fixture
def spawner():
    s = Spawner(warm=("json",))
    yield s
    s.close()


def _module(tmp_path, body: str) -> dict:
    (tmp_path / "probe.py").write_text(textwrap.dedent(body))
    return dict(os.environ, PYTHONPATH=str(tmp_path), PROBE="yes")


def test_a_warm_process_has_its_pipes_argv_env_cwd_and_exit_code(spawner, tmp_path):
    env = _module(
        tmp_path,
        """
        import os, sys
        line = sys.stdin.readline().strip()
        print("READY", line, sys.argv[1:], os.environ["PROBE"], os.getcwd(), os.getpgrp() == os.getpid(), flush=True)
        print("to the log", file=sys.stderr)
        sys.exit(int(line))
    """,
    )
    log = open(tmp_path / "log", "wb")
    p = spawner.spawn("probe", ["a", "b"], env=env, cwd=str(tmp_path), stderr_fd=log.fileno())
    log.close()
    p.stdin.write(b"7\n")
    p.stdin.flush()
    out = b""
    while b"\n" not in out:
        out += p.stdout.read(4096) or b""
    assert out.decode().split() == ["READY", "7", "['a',", "'b']", "yes", str(tmp_path), "True"]
    assert p.wait(30) == 7 and p.returncode == 7
    p.stdin.close()
    p.stdout.close()
    assert (tmp_path / "log").read_text() == "to the log\n"


def test_signals_and_passed_descriptors(spawner, tmp_path):
    env = _module(
        tmp_path,
        """
        import os, sys, time
        fd = int(sys.argv[1])
        os.write(fd, b"through the lane's descriptor")
        time.sleep(60)
    """,
    )
    r, w = os.pipe()
    target = 77
    os.dup2(w, target)
    os.close(w)
    log = open(tmp_path / "log", "wb")
    p = spawner.spawn("probe", [str(target)], env=env, stderr_fd=log.fileno(), pass_fds=(target,))
    log.close()
    os.close(target)
    assert os.read(r, 100) == b"through the lane's descriptor"  # at the number it was given
    assert p.poll() is None
    p.send_signal(signal.SIGTERM)
    assert p.wait(30) == -signal.SIGTERM
    os.close(r)
    p.stdin.close()
    p.stdout.close()


def test_a_warm_flight_is_the_cold_flight_to_the_byte(tmp_path):
    cold = launch.run(duration_s=6.0, seed=2, link_loss=0.05, out=tmp_path / "cold", plots=False, rrd=False)
    s = Spawner()
    try:
        warm = launch.run(
            duration_s=6.0, seed=2, link_loss=0.05, out=tmp_path / "warm", plots=False, rrd=False, spawner=s
        )
        cpu = s.cpu_s()
    finally:
        s.close()
    assert cold.returncode == warm.returncode == 0, warm.error
    assert (tmp_path / "cold" / "trajectory.csv").read_bytes() == (tmp_path / "warm" / "trajectory.csv").read_bytes()
    assert cpu > 0
    assert not children_of(os.getpid())


def test_the_server_stops_its_nodes_when_its_owner_dies(tmp_path):
    """A process that owns a spawner and a sleeping node is killed: both go."""
    code = textwrap.dedent(f"""
        import os, sys, time
        sys.path.insert(0, {str(tmp_path)!r})
        from sil.spawner import Spawner
        s = Spawner(warm=())
        log = open(os.devnull, "wb")
        p = s.spawn("probe", [], env=dict(os.environ, PYTHONPATH={str(tmp_path)!r}), stderr_fd=log.fileno())
        print(s.proc.pid, p.pid, flush=True)  # noqa
        time.sleep(60)
    """)
    (tmp_path / "probe.py").write_text("import time\ntime.sleep(60)\n")
    owner = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    server, node = (int(x) for x in owner.stdout.readline().split())
    owner.kill()
    owner.wait()
    owner.stdout.close()
    for pid in (server, node):
        for _ in range(300):  # waits for what happens; only a broken server reaches the end
            if _gone(pid):
                break
            time.sleep(0.05)
        else:
            raise AssertionError(f"process {pid} outlived its owner")


def _gone(pid: int) -> bool:
    """No such process, or only its zombie (whoever adopted it has not reaped it yet)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True
