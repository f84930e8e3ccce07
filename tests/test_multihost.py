"""One vehicle per host, as in the paper: three network namespaces joined by veth links.

The test builds its own hosts (namespaces, a bridge in a fourth namespace, veth pairs)
and removes them after; the leader's LOCAL_POSITION_NED crosses real interfaces.
"""

import csv
import os
import shutil
import subprocess
import sys

import pytest

from sil import fleetfile, launch
from sil import scenario as scenario_mod
from tests.conftest import children_of, stop_sessions

pytestmark = pytest.mark.flight
SUBNET = "10.231.7"


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=20)


@pytest.fixture
def hosts():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 to create network namespaces")
    tag = f"sil{os.getpid() % 100000}"
    names = [f"{tag}-{i}" for i in (1, 2, 3)]
    switch = f"{tag}-sw"
    made = []
    try:
        for ns in [switch, *names]:
            r = _ip("netns", "add", ns, check=False)
            if r.returncode:
                pytest.skip(f"cannot create network namespaces here: {r.stderr.strip()}")
            made.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        _ip("-n", switch, "link", "add", "br0", "type", "bridge")
        _ip("-n", switch, "link", "set", "br0", "up")
        for i, ns in enumerate(names, start=1):
            _ip("link", "add", f"{tag}h{i}", "netns", ns, "type", "veth", "peer", "name", f"{tag}s{i}", "netns", switch)
            _ip("-n", ns, "addr", "add", f"{SUBNET}.{i}/24", "dev", f"{tag}h{i}")
            _ip("-n", ns, "link", "set", f"{tag}h{i}", "up")
            _ip("-n", switch, "link", "set", f"{tag}s{i}", "master", "br0")
            _ip("-n", switch, "link", "set", f"{tag}s{i}", "up")
        yield [fleetfile.Host(f"{SUBNET}.{i}", ("ip", "netns", "exec", ns)) for i, ns in enumerate(names, start=1)]
    finally:
        for ns in made:
            _ip("netns", "del", ns, check=False)


def test_formation_across_three_hosts(hosts, tmp_path):
    fleet = tmp_path / "fleet.toml"
    fleet.write_text(
        "".join(f'[[host]]\naddress = "{h.address}"\ncommand = {list(h.command)!r}\n'.replace("'", '"') for h in hosts)
    )
    res = launch.run(fleet_file=fleet, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    m = res.metrics
    assert m["steady_error_m"] < 0.02 and m["settle_time_s"] < 5.0 and m["link_loss_total"] == 0
    reports = [(tmp_path / "run" / f"vehicle{i}.json").read_text() for i in (2, 3)]
    assert all('"received": 1801' in r for r in reports)  # every leader sample crossed the veth links
    assert not children_of(os.getpid())


def test_fleet_file_errors_are_named(tmp_path):
    bad = tmp_path / "fleet.toml"
    bad.write_text('[[host]]\naddress = "not-an-ip"\n')
    with pytest.raises(scenario_mod.ScenarioError, match="IPv4"):
        fleetfile.load(bad)
    bad.write_text('[[host]]\naddress = "10.0.0.1"\nport = 3\n')
    with pytest.raises(scenario_mod.ScenarioError, match="unknown key 'port'"):
        fleetfile.load(bad)
    bad.write_text('[[host]]\naddress = "10.0.0.1"\n')
    with pytest.raises(scenario_mod.ScenarioError, match="1 host"):
        fleetfile.for_fleet(fleetfile.load(bad), 3, "127.0.0.1")


def test_a_sweep_on_a_scheduler_and_a_worker_in_two_other_hosts(hosts, tmp_path):
    """`dask scheduler` on one host, `dask worker` on another, the sweep's client beside the
    scheduler: the flights are flown on the worker's host (on its own loopback)."""
    sched_host, worker_host = hosts[0], hosts[1]
    address = f"tcp://{sched_host.address}:8786"
    spec = tmp_path / "sweep.toml"
    spec.write_text('scenario = "paper_triangle"\nrepeats = 2\n[grid]\nduration_s = [3.0]\n')
    procs = []
    try:
        procs.append(
            subprocess.Popen(
                [
                    *sched_host.command,
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_scheduler",
                    "--host",
                    sched_host.address,
                    "--port",
                    "8786",
                    "--no-dashboard",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
        procs.append(
            subprocess.Popen(
                [
                    *worker_host.command,
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    address,
                    "--host",
                    worker_host.address,
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--name",
                    "worker-on-host-2",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
        res = subprocess.run(
            [
                *sched_host.command,
                sys.executable,
                "-m",
                "analysis.sweep",
                str(spec),
                "--out",
                str(tmp_path / "out"),
                "--scheduler",
                address,
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert res.returncode == 0, res.stdout + res.stderr
    finally:
        stop_sessions(procs)
    with open(tmp_path / "out" / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and all(r["error"] == "" for r in rows)
    assert all(r["worker"].startswith(f"tcp://{worker_host.address}:") for r in rows)
    assert all(r["complete"] == "True" and float(r["flown_s"]) == 3.0 for r in rows)
    assert not children_of(os.getpid())
