"""What a sweep's Dask worker runs: one flight, to its row (analysis/sweep.py submits it).

A task names its function by module, so that a worker keeps this module, and with it its
fork server, from one flight to the next. A function of the module run as
`python -m analysis.sweep` is `__main__`'s, which Dask ships by value with fresh globals
each time: every flight would start a fork server of its own.
"""

from __future__ import annotations

import os
import resource
import shutil
import time
from pathlib import Path


def _cpu_s() -> float:
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _pin(cpus_per_worker: int | None, cpus: list[int] | None) -> None:
    """Pin this worker thread, and so the flight's processes and lanes, to the worker's own
    CPUs (worker k of a LocalCluster gets CPUs k * n .. k * n + n - 1 of `cpus`, the CPUs the
    sweep was started with)."""
    if not cpus_per_worker or not cpus:
        return
    from distributed import get_worker

    try:
        index = int(get_worker().name)
    except (ValueError, TypeError):
        return
    os.sched_setaffinity(0, [cpus[(index * cpus_per_worker + k) % len(cpus)] for k in range(cpus_per_worker)])


class _Warm:
    """This worker process's fork server (sil/spawner.py), kept for all its flights, and
    how many it has forked."""

    spawner = None
    flights = 0


def _spawner():
    """(the fork server, the CPU it took to start in s, or None when it was already up)."""
    from sil.spawner import Spawner

    if _Warm.spawner is None or not _Warm.spawner.alive():
        _Warm.spawner, _Warm.flights = Spawner(), 0
        return _Warm.spawner, _Warm.spawner.cpu_s()
    return _Warm.spawner, None


def fly_point(task: dict) -> dict:
    """One flight on a worker: its row (never raises: a failure is the row's error).

    The row's cpu_s is every process of the flight: this worker's own CPU while it flew (the
    launcher's work), and its nodes'. The fork server's own start, once a worker, is not a
    flight's: the first flight's row gives it as warm_up_cpu_s."""
    import tomli_w

    from sil import launch

    _pin(task.get("cpus_per_worker"), task.get("cpus"))
    pinned = sorted(os.sched_getaffinity(0))
    out = Path(task["out"])
    if out.exists():
        shutil.rmtree(out)  # a flight cut short before: flown again from the start
    out.mkdir(parents=True)
    scenario = out / "point.toml"
    with open(scenario, "wb") as fh:
        tomli_w.dump(task["scenario"], fh)
    t0, c0 = time.monotonic(), _cpu_s()
    metrics, error, spawner, warm_up, server = {}, None, None, None, None
    try:
        if task.get("warm", True):
            spawner, warm_up = _spawner()
            _Warm.flights += 1
            server = {"pid": spawner.proc.pid, "flight": _Warm.flights}
            c0 += spawner.cpu_s() if warm_up is None else warm_up  # a just-started server has just said
        # without --keep only metrics.json stays: no tlog (no metric comes from it) and no
        # trajectory.csv (its metrics come from the same values in memory) are made
        keep = bool(task.get("keep"))
        res = launch.run(
            scenario=scenario,
            out=out,
            plots=False,
            quiet=True,
            spawner=spawner,
            pack=_pack_size(scenario, bool(task.get("cpus_per_worker"))),
            tlog=keep,
            trajectory=keep,
        )
        metrics, error = res.metrics, res.error
        if error is None and res.returncode:
            error = f"the flight exited {res.returncode}"
    except Exception as exc:  # a bad point or a dead node: the row says so, the sweep goes on
        error = f"{type(exc).__name__}: {exc}"
    wall = time.monotonic() - t0
    try:
        cpu = _cpu_s() + (spawner.cpu_s() if spawner else 0.0) - c0  # every process of the flight
    except Exception:  # the server went with the flight: its CPU is not known
        cpu = None
    if not task.get("keep"):
        for p in out.iterdir():
            if p.name != "metrics.json":
                shutil.rmtree(p) if p.is_dir() else p.unlink()
    row = {
        "key": task["key"],
        "values": task["values"],
        "seed": task["seed"],
        "wall_s": wall,
        "cpu_s": cpu,
        "error": error or "",
        "worker": _worker_address(),
        "cpus": pinned,
        "fork_server": server,
    }
    if warm_up is not None:
        row["warm_up_cpu_s"] = warm_up
    row["metrics"] = {k: v for k, v in metrics.items() if _scalar(v) and k not in ("wall_s", "error", "seed")}
    if isinstance(metrics.get("wall_s"), (int, float)):
        row["metrics"]["loop_wall_s"] = metrics["wall_s"]  # the flight loop alone; the row's wall_s is the whole flight
    return row


def _pack_size(scenario: Path, pinned: bool) -> int:
    """The flight's vehicles per pack (sil/pack.py): the same flight to the byte, for less
    CPU than a process pair per vehicle (the 3-vehicle triangle in one pack: about 170 against
    215 us a vehicle-period). On the sweep's own LocalCluster (`pinned`) a flight flies in one
    pack per CPU its worker was given. A worker of a cluster of one's own is one of a worker
    process per CPU, one thread each (docs/sweeps.md), so its flight is one pack. A mesh
    cannot be packed in lockstep: 0, unpacked."""
    from bridge import lanes
    from sil import scenario as scenario_mod

    sc = scenario_mod.load(scenario)
    if sc.topology == "mesh":
        return 0
    return -(-sc.vehicles // max(1, len(lanes.usable_cpus()))) if pinned else sc.vehicles


def _worker_address() -> str:
    from distributed import get_worker

    try:
        return get_worker().address
    except ValueError:  # not on a worker (called directly)
        return ""


def _scalar(v) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def stop_flights() -> int:
    """Ctrl-C on the client: every fleet this worker is flying is stopped."""
    from sil import fleet

    return fleet.stop_all()
