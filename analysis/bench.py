"""The benchmark: how fast the SIL flies, against the same work in one process.

    python -m bridge.bench --json FILE [--runs 5] [--sizes 1,3,10,30] [--rt-sizes 3,10,20]
                           [--scale-sizes 40,60,100] [--startup-sizes 3,30,100] [--lockstep-big 100]

Each figure is the median of --runs runs (at least 5 for the published table):
- the paper's 3-vehicle 20 s flight in lockstep through the real launcher (processes, UDP,
  MAVLink), as the command line flies it (a pack per CPU): flight-loop wall time and
  real-time factor (rtf_3), and the whole command's wall time as typed (start-up, the flight,
  the run folder's files and figures: command_s_3); and in
  the same alternation as process pairs (`--pack 0`, rtf_3_pairs);
- the same flight with every vehicle on GNSS (`--sensors gnss`, the EKF in each controller),
  flown in alternation with the truth flights: rtf_3_gnss and its ratio to rtf_3
  (gnss_over_truth); and, alone, the sensor models' and the EKF's cost per vehicle-period
  (alone_us: sensor_models_gnss, estimator_ekf_gnss);
- the same flight without flight.rrd (`--no-rrd`), in the same alternation: rtf_3_without_rrd,
  rrd_rtf_ratio (with / without) and the whole run() call's wall time both ways (call_s_3,
  call_s_3_without_rrd: writing the recording is there, after the flight loop);
- the floor: the same FDMs and controllers stepped in one process with no sockets, at the
  same rates (floor_rtf_3), and the ratio of SIL time to floor time;
- lockstep scaling for N vehicles (rtf_by_n), with the nodes' CPU per vehicle-period (cpu_us_by_n),
  and the largest N again as process pairs without lanes (the kernel interleaving the nodes
  period by period);
- realtime at 90 Hz for N vehicles: tick interval p50, p99 and max, and the share of missed
  deadlines (a tick that starts a whole period late) (realtime_by_n); and the 3 vehicles
  again while a ground station throws 10,000 commands at the leader's API port over the
  flight (realtime_flood_3);
- a sweep of the 3-vehicle triangle (20 s flights, one per seed) on a Dask LocalCluster with
  2 workers and with 1: flights per second, and CPU per flight (every process of the flight)
  (sweep_flights_per_s, sweep_cpu_per_flight_s, sweep_by_workers), and that CPU over the
  floor's time for the same flight at the host's speed then (sweep_cpu_per_flight_over_floor);
  a lone worker is given every CPU, so it is flown again on one CPU ("1x1cpu"), as each of
  the two workers has:
  the ratio of the two at the same CPUs a worker is how the throughput scales with workers
  (sweep_speedup_2_over_1, sweep_speedup_2_over_1_same_cpus);
- fleets at scale, one run each, warm-started from a fork server as the command line does:
  start-up (launch to GO) by fleet size, warm and cold (startup_by_n); lockstep at 100
  vehicles (lockstep_big), that fleet's whole command as typed (lockstep_big_command), and
  again in a pack per CPU (lockstep_big_packed); realtime at
  40, 60 and 100 vehicles: missed ticks, p99 lateness, crashes and leader samples lost
  (realtime_at_scale), and again in packs of 10 (realtime_at_scale_packed); the CPU per
  vehicle-period of each;
- realtime_capacity (--capacity-max): the largest fleet that holds 90 Hz as the launcher
  flies it, by bisection, with its model: the cold FDM's bound, the fleet the measured CPU
  a vehicle-period fills the CPUs with, the share of them the fleet that held kept busy,
  and the host's steadiness (host_steadiness: its slower stretches against its faster);
- where the time goes in one control period: each node's own section timers (wall time,
  so it includes time spent preempted) and CPU time, and the same pieces measured alone;
- with valgrind on the PATH (or --instructions): the instructions of one vehicle-period of
  the floor and of a lockstep pack, their ratio, and of each piece alone
  (analysis/instructions.py), figures that do not move with the host's speed.
Timing is measured here only; tests check behaviour.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import math
import os
import platform
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import timeit
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from analysis import instructions as instructions_mod
from bridge import compiled, lanes, runtime
from controllers import kernels
from sil import launch
from sil import scenario as scenario_mod


def _median(xs):
    return statistics.median(xs) if xs else None


def sil_once(
    n: int,
    duration_s: float = 20.0,
    use_lanes: bool = True,
    sensors: str | None = None,
    rrd: bool = True,
    pack: int | None = None,
) -> dict:
    """One lockstep flight through launch.run, in packs of `pack` (None: as the command line
    flies it, a pack per CPU; 0: process pairs): its flight loop's wall time and real-time
    factor, the whole call's wall time (`call_s`: start-up, the flight, the run folder's files,
    flight.rrd unless rrd is False) and the nodes' timers."""
    with tempfile.TemporaryDirectory(prefix="silbench-") as tmp:
        t0 = time.perf_counter()
        res = launch.run(
            vehicles=n,
            duration_s=duration_s,
            out=Path(tmp) / "run",
            plots=False,
            use_lanes=use_lanes,
            sensors=sensors,
            rrd=rrd,
            pack=pack,
        )
        call = time.perf_counter() - t0
        if res.returncode:
            raise RuntimeError(f"benchmark flight failed: {res.error}")
        loop = res.metrics["wall_s"]
        out = {"loop_s": loop, "rtf": duration_s / loop, "call_s": call, "nodes": _node_timing(Path(tmp) / "run")}
    return out


def _node_timing(run: Path) -> dict:
    """Each node's section timers and CPU time, per vehicle-period (us), from a run folder."""
    sc = scenario_mod.load(run / "scenario.toml")
    n, periods = sc.vehicles, sc.periods + 1  # frames 0 .. periods
    ctrl: dict[str, Any] = {}
    sim: dict[str, Any] = {}
    cpu_c = cpu_s = 0.0
    for i in range(1, n + 1):
        c = json.loads((run / f"vehicle{i}.json").read_text())
        s = json.loads((run / f"sim{i}.json").read_text())
        for k, v in c["timing_s"].items():
            ctrl[k] = ctrl.get(k, 0.0) + v
        for k, v in s["timing_s"].items():
            sim[k] = sim.get(k, 0.0) + v
        cpu_c += c["cpu_s"] or 0.0
        cpu_s += s["cpu_s"] or 0.0
    per = 1e6 / (periods * n)
    return {
        "controller_us": {k: v * per for k, v in ctrl.items()},
        "sim_us": {k: v * per for k, v in sim.items()},
        "controller_cpu_us": cpu_c * per,
        "sim_cpu_us": cpu_s * per,
    }


def command_once(n: int = 3, duration_s: float | None = None) -> float:
    """Wall time (s) of `python -m bridge.launch --vehicles n [--duration d]` as a user types
    it: start-up, the flight and the whole run folder (trajectory.csv, flight.tlog,
    flight.rrd, metrics.json, the figures)."""
    with tempfile.TemporaryDirectory(prefix="silbench-") as tmp:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "bridge.launch", "--vehicles", str(n), "--out", str(Path(tmp) / "run")]
            + ([] if duration_s is None else ["--duration", f"{duration_s:g}"]),
            check=True,
            capture_output=True,
            timeout=600,
        )
        return time.perf_counter() - t0


def floor_once(n: int, duration_s: float = 20.0) -> float:
    """Real-time factor of the same FDMs and per-vehicle steps in one process, no sockets:
    the fleet loop the analytical reference model flies (controllers/fleet_loop.py), on JSBSim."""
    from controllers.fleet_loop import FleetLoop
    from controllers.law import VehicleState
    from controllers.step import VehicleStep
    from nodes.fdm import Multirotor

    sc = scenario_mod.with_overrides(scenario_mod.load(), vehicles=n, duration_s=duration_s)
    fdms = [
        Multirotor(
            sc.initial_position(i + 1),
            origin_lat_deg=sc.origin_lat_deg,
            origin_lon_deg=sc.origin_lon_deg,
            fdm_rate_hz=sc.fdm_rate_hz,
            vehicle=sc.airframe(i + 1),
        )
        for i in range(n)
    ]
    loop = FleetLoop(sc, [VehicleStep(i + 1, sc, f.model) for i, f in enumerate(fdms)])
    runtime.start_flight()  # as the nodes do
    try:
        t0 = time.perf_counter()
        for k in range(sc.periods + 1):
            t = k / sc.control_rate_hz
            states = [VehicleState(t, s.r, s.v, s.R, s.w) for s in (f.state() for f in fdms)]
            results = loop.update(t, states)
            if k < sc.periods:
                for f, res in zip(fdms, results, strict=True):
                    f.set_throttles(res.output.throttles)
                    f.step(sc.substeps)
        return duration_s / (time.perf_counter() - t0)
    finally:
        gc.unfreeze()  # this process goes on to launch fleets


def _flood(sock, count: int, duration_s: float, done: threading.Event, sent: list) -> None:
    """Wait for the leader's first telemetry on its API port, then send `count` commands
    over `duration_s`: requests answered, and gotos refused (farther than max_goto_m)."""
    from bridge.mavlink_io import mavlink2 as M

    g = M.MAVLink(None, srcSystem=255, srcComponent=190)
    packets = [
        g.command_long_encode(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0).pack(g),
        g.command_int_encode(
            1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, float("nan"), int(20e7), int(-45e7), 2.0
        ).pack(g),
    ]
    try:
        _, node = sock.recvfrom(4096)
    except OSError:
        return
    t0 = time.monotonic()
    for k in range(count):
        if done.is_set():
            break
        sock.sendto(packets[k % 2], node)
        sent[0] += 1
        lag = t0 + (k + 1) * duration_s / count - time.monotonic()
        if lag > 0 and k % 10 == 9:
            time.sleep(lag)


def realtime_once(n: int, duration_s: float, flood: int = 0) -> dict:
    with tempfile.TemporaryDirectory(prefix="silbench-") as tmp:
        run = Path(tmp) / "run"
        api, thread, done, sent = 0, None, threading.Event(), [0]
        if flood:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind(("127.0.0.1", 0))
            sock.settimeout(30.0)
            api = sock.getsockname()[1]
            thread = threading.Thread(target=_flood, args=(sock, flood, duration_s * 0.9, done, sent), daemon=True)
            thread.start()
        try:
            res = launch.run(
                vehicles=n, duration_s=duration_s, realtime=True, gcs="none", out=run, plots=False, api_port_base=api
            )
        finally:
            done.set()
            if thread:
                thread.join(5)
                sock.close()
        if res.returncode:
            raise RuntimeError(f"benchmark flight failed: {res.error}")
        intervals, ticks, missed = [], 0, 0
        for i in range(1, n + 1):
            s = json.loads((run / f"sim{i}.json").read_text())
            intervals += s["tick_intervals_us"]
            ticks += s["ticks"]
            missed += s["missed_deadlines"]
        answered = json.loads((run / "vehicle1.json").read_text())["gcs_requests"]
    intervals.sort()

    def pick(q: float) -> float:  # the q-quantile of the intervals, ms
        return intervals[min(len(intervals) - 1, int(q * (len(intervals) - 1)))] / 1e3

    out = {
        "p50_ms": pick(0.5),
        "p99_ms": pick(0.99),
        "max_ms": intervals[-1] / 1e3,
        "missed_share": missed / ticks if ticks else None,
        "ticks": ticks,
    }
    if flood:
        out["commands_sent"] = sent[0]
        out["commands_handled"] = answered
    return out


def startup_once(n: int, warm: bool) -> dict:
    """Seconds from the launch to the fleet's GO for n vehicles: forked warm from a fork server
    of the run's own (its start counted in) as the command line does, or each node cold."""
    with tempfile.TemporaryDirectory(prefix="silbench-") as tmp:
        res = launch.run(vehicles=n, duration_s=0.5, out=Path(tmp) / "run", plots=False, warm_start=warm)
        if res.returncode:
            raise RuntimeError(f"benchmark flight failed: {res.error}")
        return {"ready_s": res.metrics["startup_s"]}


def at_scale_once(n: int, duration_s: float, realtime: bool, pack: int | None = 0, ports: bool = False) -> dict:
    """n vehicles, warm-started as the command line does, in packs of `pack` (0: a process
    pair each; None: the launcher's default rule): lockstep (real-time factor, CPU per vehicle-period) or realtime at 90 Hz
    (the realtime health of metrics.json, crashes, leader samples lost). `ports`: with the
    ground-station stream and the API ports a realtime flight has by default (udpout to
    14550, vehicle i's port 14540 + i - 1); else without."""
    with tempfile.TemporaryDirectory(prefix="silbench-") as tmp:
        res = launch.run(
            vehicles=n,
            duration_s=duration_s,
            realtime=realtime,
            gcs=None if ports else "none",
            api_port_base=None if ports else 0,
            out=Path(tmp) / "run",
            plots=False,
            warm_start=True,
            pack=pack,
        )
        m = res.metrics
        if res.returncode:
            raise RuntimeError(f"benchmark flight failed: {res.error}")
        out = {
            "startup_s": m["startup_s"],
            "loop_s": m["wall_s"],
            "rtf": m["realtime_factor"],
            "pack": m["pack"],
            "cpu_us_per_vehicle_period": _cpu_per_vehicle_period(Path(tmp) / "run", n),
        }
        if realtime:
            rt = m["realtime"]
            out.update(
                missed_pct=rt["missed_pct"],
                p99_lateness_ms=rt["p99_lateness_ms"],
                max_lateness_ms=rt["max_lateness_ms"],
                ok=rt["ok"],
                crashes=len(m["crashes"]),
                leader_samples_lost=m["link_loss_total"],
                # sent before the receiver stopped flying but never read: a late, overloaded fleet
                leader_samples_unread_at_end=m["link_in_flight_at_end_total"],
            )
        return out


def holds(r: dict) -> bool:
    """A realtime flight held its rate: under 0.1 % of ticks missed, p99 lateness under 5 ms
    (the launcher's own judgement, metrics.json realtime.ok) and no crash."""
    return bool(r.get("ok")) and not r.get("crashes")


def realtime_capacity(
    lo: int = 3,
    hi: int = 128,
    duration_s: float = 10.0,
    log=lambda m: print(m, file=sys.stderr, flush=True),
    fly=None,
    steadiness=None,
) -> dict:
    """The largest fleet that holds 90 Hz as the launcher flies it by default (process pairs
    up to launch.AUTO_PACK_ABOVE vehicles, packs of launch.AUTO_PACK past it; the
    ground-station stream and the API ports a realtime flight has), by bisection
    between `lo` and `hi` vehicles, one `duration_s` flight a probe; with the model that
    explains it: the FDM's cost after a tick's idle (four 360 Hz steps after 11.1 ms,
    measured here) x N x 90 Hz, against the CPUs; and the CPU a vehicle-period measured at
    the capacity x N x 90 Hz against the CPUs, as it is and in the host's slower stretches
    (host_steadiness' slow_ratio: a fleet holds only if its ticks fit their period there
    too). `fly(n) -> at_scale_once's dict` flies a probe, `steadiness() -> host_steadiness'
    dict` measures the host (tests give their own)."""
    fly = fly or (lambda n: at_scale_once(n, duration_s, realtime=True, pack=None, ports=True))
    steadiness = steadiness or host_steadiness
    probes: dict[int, dict] = {}

    def probe(n: int) -> bool:
        log(f"realtime capacity: {n} vehicles ...")
        probes[n] = fly(n)
        return holds(probes[n])

    if not probe(lo):
        best = 0
    else:
        best, bad = lo, hi + 1
        if probe(hi):
            best = hi
        else:
            bad = hi
            while bad - best > 1:
                mid = (best + bad) // 2
                if probe(mid):
                    best = mid
                else:
                    bad = mid
    cold_us = None
    try:
        from nodes.fdm import Multirotor

        sc = scenario_mod.load()
        o = Multirotor(
            sc.initial_position(1),
            origin_lat_deg=sc.origin_lat_deg,
            origin_lon_deg=sc.origin_lon_deg,
            fdm_rate_hz=sc.fdm_rate_hz,
        )
        cold_us = fdm_after_idle(o, gaps_ms=(11.1,), n=100)["fdm_step_4x360Hz_after_11.1ms_idle"]
    except Exception as exc:  # the model is an explanation, not the figure: say why it is missing
        log(f"realtime capacity: no FDM model ({exc})")
    cpus = len(lanes.usable_cpus())
    rate = scenario_mod.load().control_rate_hz
    host: dict | None = None
    try:
        host = steadiness()
    except Exception as exc:  # as the FDM model: an explanation, not the figure
        log(f"realtime capacity: no host steadiness ({exc})")
    at = probes.get(best, {}).get("cpu_us_per_vehicle_period")
    cpu_bound = cpus * 1e6 / (at * rate) if at else None
    return {
        "realtime_capacity": best,
        "probes": {str(k): v for k, v in sorted(probes.items())},
        "model": {
            "fdm_cold_us": cold_us,
            "cpus": cpus,
            "control_rate_hz": rate,
            # the fleet the cold FDM alone would fill the CPUs with: an upper bound
            "fdm_bound_vehicles": None if not cold_us else cpus * 1e6 / (cold_us * rate),
            "cpu_us_per_vehicle_period_at_capacity": at,
            # the fleet that CPU cost fills the CPUs with; and in the host's slower stretches
            "cpu_bound_vehicles": cpu_bound,
            # the share of the CPUs the largest fleet that held kept busy: the headroom holding takes
            "cpu_share_at_capacity": None if not cpu_bound else best / cpu_bound,
            "host": host,
            "slow_stretch_bound_vehicles": None if not (cpu_bound and host) else cpu_bound / host["slow_ratio"],
        },
    }


def _cpu_per_vehicle_period(run: Path, n: int) -> float | None:
    """Every node's CPU time (a pack's shared among its nodes) over vehicles x periods, us."""
    total, periods = 0.0, 0
    for i in range(1, n + 1):
        sim, ctrl = (json.loads((run / f"{f}{i}.json").read_text()) for f in ("sim", "vehicle"))
        if sim.get("cpu_s") is None or ctrl.get("cpu_s") is None:
            return None
        total += sim["cpu_s"] + ctrl["cpu_s"]
        periods += max(1, ctrl["frames"])
    return 1e6 * total / periods


def sweep_once(flights: int, workers: int, cpus_per_worker: int | None = None) -> dict:
    """A sweep of `flights` triangles (one seed each) on `workers` local workers (each with
    `cpus_per_worker` CPUs, or the CPUs shared out), the cluster's start-up included (not
    Dask's import, which a process pays once: the first of several sweeps would carry it alone)."""
    import distributed  # noqa: F401  # before the clock: see above

    from analysis import sweep

    with tempfile.TemporaryDirectory(prefix="silbench-") as tmp:
        spec = Path(tmp) / "sweep.toml"
        spec.write_text(f'scenario = "paper_triangle"\nrepeats = {flights}\n')
        t0 = time.monotonic()
        s = sweep.run(spec, Path(tmp) / "out", workers=workers, cpus_per_worker=cpus_per_worker, quiet=True)
        wall = time.monotonic() - t0
    if s["failed"]:
        raise RuntimeError(f"{s['failed']} benchmark sweep flights failed")
    return {
        "flights": flights,
        "workers": workers,
        "cpus_per_worker": cpus_per_worker,
        "wall_s": wall,
        "flights_per_s": flights / wall,
        "cpu_per_flight_s": s["cpu_per_flight_s"],
        "wall_per_flight_s": s["wall_per_flight_s"],
    }


def pieces() -> dict:
    """The parts of one vehicle's control period, each timed alone (us)."""
    from bridge import mavlink_io, trajectory, xplane
    from controllers.cascade import VehicleController
    from controllers.law import Reference, VehicleState
    from nodes.fdm import Multirotor

    o = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9)
    flat = o.flat_state()
    pkt = xplane.encode_state_flat(flat[0], 0.0, *flat[1:])
    s = xplane.decode_state(pkt)
    c = VehicleController(o.model)
    n_rotors = len(o.model.rotors)
    mav, rx = mavlink_io.encoder(1), mavlink_io.parser()
    lpn = mavlink_io.encode_local_position(mav, 1.0, s.r, s.v)
    frame = xplane.encode_throttles((0.1,) * n_rotors, 1 / 90)
    raw = (1.0, 1, s.r, s.v, s.euler_ned, s.w, s.throttles, 20.9, (1.0, 2.0, 3.0))
    env = dict(
        o=o,
        xplane=xplane,
        pkt=pkt,
        s=s,
        c=c,
        VehicleState=VehicleState,
        Reference=Reference,
        flat=flat,
        n_rotors=n_rotors,
        mavlink_io=mavlink_io,
        mav=mav,
        rx=rx,
        lpn=lpn,
        frame=frame,
        trajectory=trajectory,
        raw=raw,
    )

    def us(stmt, n=5000):
        return min(timeit.repeat(stmt, number=n, repeat=3, globals=env)) / n * 1e6

    sensing = _sensing_pieces()
    return {
        **sensing,
        "fdm_step_4x360Hz": us("o.step(4)", 2000),
        "fdm_state_read": us("o.flat_state()"),
        "control_law": us("c.step(VehicleState(0.0, s.r, s.v, s.R, s.w), Reference((0.0, 0.0, 2.0)))"),
        "xplane_encode_state": us("xplane.encode_state_flat(flat[0], 0.0, *flat[1:])"),
        "xplane_decode_state": us("xplane.decode_state(pkt)"),
        "xplane_encode_throttles": us("xplane.encode_throttles((0.1,) * n_rotors, 1 / 90)"),
        "xplane_decode_throttles": us("xplane.decode_throttles(frame)"),
        "mavlink_encode_lpn": us("mavlink_io.encode_local_position(mav, 1.0, s.r, s.v)"),
        "mavlink_decode_lpn": us("mavlink_io.fast_local_position(lpn)"),
        "row_pack": us("trajectory.pack_raw(*raw)"),
        **fdm_after_idle(o),
    }


def _sensing_pieces(periods: int = 900) -> dict:
    """The GNSS profile's sensor models and the EKF, per vehicle-period (us), on the readings
    of a hovering vehicle (every sensor at its rate: the EKF's mean cost over the periods)."""
    from controllers import estimators
    from controllers.sensors import PROFILES, SensorSuite, Truth

    spec = PROFILES["gnss"]
    level = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    truths = [Truth(k / 90.0, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), level, (0.0, 0.0, 0.0), (0.0, 0.0, 9.796)) for k in
              range(periods)]  # fmt: skip
    suite = SensorSuite(spec, 0, 1, 90.0)
    t0 = time.perf_counter()
    readings = [suite.sample(k, tr) for k, tr in enumerate(truths)]
    models = (time.perf_counter() - t0) / periods
    best = math.inf
    for _ in range(3):
        ekf = estimators.build("ekf", {}, estimators.EstimatorSetup(1, 90.0, 9.796, spec))
        t0 = time.perf_counter()
        for rd in readings:
            ekf.update(rd)
        best = min(best, (time.perf_counter() - t0) / periods)
    return {"sensor_models_gnss": models * 1e6, "estimator_ekf_gnss": best * 1e6}


def fdm_after_idle(o, gaps_ms=(1.0, 11.1), n: int = 200) -> dict:
    """The FDM's period (four 360 Hz steps, us) when it follows an idle gap: what a realtime
    vehicle pays each tick, against back to back in `pieces`. On a shared VM the caches decay
    while the CPU idles (the host runs other work on it), and the step costs more the longer
    the gap: this is the host's, not the code's."""
    out = {}
    for gap in gaps_ms:
        total = 0.0
        for _ in range(n):
            time.sleep(gap / 1e3)
            t0 = time.perf_counter()
            o.step(4)
            total += time.perf_counter() - t0
        out[f"fdm_step_4x360Hz_after_{gap:g}ms_idle"] = total / n * 1e6
    return out


# The fixed workload (_work) of `n` loop turns, paced at `rate` Hz for `ticks` ticks in this
# child, pinned to `cpu` (-1: not pinned); the seconds each tick's work took, as JSON.
_PACED = (
    "import json, os, sys, time\n"
    "from analysis.bench import _work as work\n"
    "n, rate, ticks, cpu = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])\n"
    "if cpu >= 0 and hasattr(os, 'sched_setaffinity'):\n    os.sched_setaffinity(0, {cpu})\n"
    "out, due = [], time.monotonic() + 1.0 / rate\n"
    "for _ in range(ticks):\n"
    "    time.sleep(max(0.0, due - time.monotonic()))\n"
    "    t0 = time.perf_counter(); work(n)\n"
    "    out.append(time.perf_counter() - t0); due += 1.0 / rate\n"
    "print(json.dumps(out))\n"
)


def _work(n: int) -> int:
    """host_steadiness' workload: n turns of a pure-Python loop (the interpreter's own work)."""
    x = 0
    for i in range(n):
        x += i * i
    return x


def steadiness_of(alone: list[float], together: list[list[float]]) -> dict:
    """The host's steadiness from a fixed workload's times (s) in one stretch: `alone`, one
    process by itself; `together`, one process per CPU at once, just after. `slow_ratio`:
    the 90th percentile of the times alone over their 10th (the host's slower stretches
    against its faster: 1.0 on a steady CPU); `busy_ratio`: the median with every CPU busy
    over the median alone (what a CPU loses while the others work too: 1.0 when the CPUs
    are truly separate)."""
    if not alone or not together or not all(together):
        raise ValueError("steadiness_of needs the workload's times alone and with every CPU busy")

    def q(xs: list[float], f: float) -> float:
        return xs[min(len(xs) - 1, int(f * len(xs)))]

    a, both = sorted(alone), sorted(x for xs in together for x in xs)
    return {
        "work_ms_p10": 1e3 * q(a, 0.1),
        "work_ms_p50": 1e3 * q(a, 0.5),
        "work_ms_p90": 1e3 * q(a, 0.9),
        "work_ms_p50_every_cpu_busy": 1e3 * q(both, 0.5),
        "slow_ratio": q(a, 0.9) / q(a, 0.1),
        "busy_ratio": q(both, 0.5) / q(a, 0.5),
    }


def host_steadiness(rate_hz: float = 90.0, ticks: int = 180, work_s: float = 0.002, rounds: int = 3) -> dict:
    """How steady this host's CPUs are, which a realtime fleet needs as headroom: a fixed
    pure-Python workload of about `work_s` paced at `rate_hz` for `ticks` ticks, in one
    process alone, then in one process per usable CPU at once (each pinned to its own),
    `rounds` times in alternation. The medians over the rounds of steadiness_of's figures,
    with each round's (`rounds_`). Every child is waited for or killed."""
    n = 100_000
    took = min(timeit.repeat(lambda: _work(n), number=1, repeat=3))  # the faster stretches: work_s at most
    turns = max(1000, int(n * work_s / max(took, 1e-6)))
    cpus = lanes.usable_cpus()

    def fly(on: list[int]) -> list[list[float]]:
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", _PACED, str(turns), str(rate_hz), str(ticks), str(c)],
                stdout=subprocess.PIPE,
                text=True,
            )
            for c in on
        ]
        try:
            return [json.loads(p.communicate(timeout=60 + 3 * ticks / rate_hz)[0]) for p in procs]
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
                    p.wait()

    each = [steadiness_of(fly([-1])[0], fly(cpus)) for _ in range(rounds)]
    out: dict[str, Any] = {k: _median([r[k] for r in each]) for k in each[0]}
    out.update(cpus=len(cpus), rate_hz=rate_hz, ticks=ticks, rounds_=each)
    return out


def machine() -> dict:
    """What ran the bench: cores, CPU model, Python, the OS, the day (UTC), and whether the
    datagrams (bridge/_wire.c) and the per-vehicle step's arithmetic (controllers/_kernels.c)
    ran compiled or on the Python paths alone."""
    model = platform.processor()
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), model)
    except OSError:
        pass
    return {
        "cpus": len(lanes.usable_cpus()),
        "cpu_model": model,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
        "compiled": compiled.wire is not None,
        "kernels": kernels.cascade is not None,
    }


def machine_line(m: dict) -> str:
    """The machine of a bench run in one line (older runs lack the CPU model, the day and
    whether the datagrams ran compiled)."""
    parts = [f"{m['cpus']} cores"] + [m[k] for k in ("cpu_model",) if m.get(k)]
    parts += [f"Python {m['python']}", m["platform"]] + [m[k] for k in ("date",) if m.get(k)]
    if m.get("compiled") and m.get("kernels"):
        parts.append("the datagrams and the per-vehicle step compiled (bridge/_wire.c, controllers/_kernels.c)")
    elif m.get("compiled"):
        parts.append("datagrams compiled (bridge/_wire.c)")
    elif "compiled" in m:
        parts.append("the Python paths alone")
    return ", ".join(parts)


ROOT = Path(__file__).resolve().parents[1]
# floor_once of whatever code is first on sys.path (older trees have it in bridge.bench)
_FLOOR_OF_TREE = (
    "import sys\n"
    "try:\n    from analysis.bench import floor_once\n"
    "except ImportError:\n    from bridge.bench import floor_once\n"
    "import controllers\n"
    "print(floor_once({n}, {d!r}), controllers.__file__)\n"
)


class AgainstError(RuntimeError):
    """The revision to compare against cannot be checked out or flown; the message says why."""


def floor_of_tree(tree: Path, n: int = 3, duration_s: float = 20.0) -> float:
    """floor_once(n, duration_s) of the code in the checkout `tree`, in a fresh interpreter
    that imports that tree's packages (not the installed ones: the child checks)."""
    proc = subprocess.run(
        [sys.executable, "-c", _FLOOR_OF_TREE.format(n=n, d=duration_s)],
        cwd=tree,
        env={**os.environ, "PYTHONPATH": str(tree)},
        capture_output=True,
        text=True,
        timeout=900,
    )
    if proc.returncode:
        tail = (proc.stderr.strip().splitlines() or ["no message"])[-1]
        raise AgainstError(f"the floor of {tree} failed: {tail}")
    rtf, where = proc.stdout.split()
    if not Path(where).resolve().is_relative_to(Path(tree).resolve()):
        raise AgainstError(f"the floor of {tree} imported {where}, not the tree's own code")
    return float(rtf)


@contextlib.contextmanager
def _worktree(rev: str):
    """A git worktree of revision `rev`, removed afterwards: (its path, its short commit)."""
    with tempfile.TemporaryDirectory(prefix="silbench-against-") as tmp:
        tree = Path(tmp) / "rev"
        made = subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev], capture_output=True, text=True
        )
        if made.returncode:
            raise AgainstError(f"cannot check out {rev!r}: {made.stderr.strip()}")
        try:
            sha = subprocess.run(
                ["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
            ).stdout.strip()
            yield tree, sha
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True)


def against(
    rev: str,
    rounds: int = 4,
    n: int = 3,
    duration_s: float = 20.0,
    log=lambda m: print(m, file=sys.stderr, flush=True),
) -> dict:
    """The floor of revision `rev` (a git worktree of it) and of the working tree, flown in
    alternation, `rounds` each, on this host in one run: both medians and their ratio
    (working tree / rev; above 1, the working tree's per-vehicle step is the cheaper)."""
    with _worktree(rev) as (tree, sha):
        theirs, ours = [], []
        for k in range(rounds):
            log(f"round {k + 1} of {rounds}: the floor of {sha}, then of the working tree ...")
            theirs.append(floor_of_tree(tree, n, duration_s))
            ours.append(floor_of_tree(ROOT, n, duration_s))
    rev_median, ours_median = _median(theirs), _median(ours)
    return {
        "against": rev,
        "against_commit": sha,
        "vehicles": n,
        "duration_s": duration_s,
        "rounds": rounds,
        "floor_rtf_against": theirs,
        "floor_rtf_working_tree": ours,
        "floor_rtf_against_median": rev_median,
        "floor_rtf_working_tree_median": ours_median,
        "floor_ratio": ours_median / rev_median,
        # each round's pair flown back to back: the host's drift between rounds cancels
        "floor_ratio_by_round": [b / a for a, b in zip(theirs, ours, strict=True)],
        "floor_ratio_median_of_rounds": _median([b / a for a, b in zip(theirs, ours, strict=True)]),
    }


def against_counted(
    rev: str,
    n: int = 3,
    short_s: float = 2.0,
    long_s: float = 20.0,
    log=lambda m: print(m, file=sys.stderr, flush=True),
) -> dict:
    """The floor of revision `rev` and of the working tree in instructions a vehicle-period
    (analysis/instructions.py: valgrind's count, which does not move with the host), and
    their ratio as a speed (rev's count / the working tree's; above 1, the working tree's
    per-vehicle step is the cheaper)."""
    if not instructions_mod.available():
        raise AgainstError("valgrind is not on the PATH: --instructions needs it")
    rate = scenario_mod.load().control_rate_hz
    with _worktree(rev) as (tree, sha):
        log(f"the floor of {sha} and of the working tree, counted (valgrind) ...")
        jobs = [(t, d) for t in (tree, ROOT) for d in (short_s, long_s)]
        try:
            with ThreadPoolExecutor(max_workers=2) as pool:
                got = list(pool.map(lambda job: instructions_mod.floor_count(n, job[1], job[0]), jobs))
        except instructions_mod.InstructionCountError as exc:
            raise AgainstError(str(exc)) from None
    theirs = instructions_mod.per_vehicle_period((got[0], got[1]), n, short_s, long_s, rate)
    ours = instructions_mod.per_vehicle_period((got[2], got[3]), n, short_s, long_s, rate)
    return {
        "against": rev,
        "against_commit": sha,
        "vehicles": n,
        "flights_s": [short_s, long_s],
        "floor_instructions_against": round(theirs),
        "floor_instructions_working_tree": round(ours),
        "floor_ratio": theirs / ours,
    }


def against_counted_table(r: dict) -> str:
    return "\n".join(
        [
            f"machine: {machine_line(machine())}",
            "",
            f"the floor (floor_once({r['vehicles']}, ...): the FDMs and per-vehicle steps in one process), in "
            "instructions a vehicle-period (valgrind's count: it does not move with the host's speed)",
            "",
            "| code | instructions a vehicle-period |",
            "| --- | --- |",
            f"| {r['against']} ({r['against_commit']}) | {r['floor_instructions_against']:,} |",
            f"| working tree | {r['floor_instructions_working_tree']:,} |",
            "",
            f"floor ratio, working tree / {r['against']} (as a speed: its count over the working tree's): "
            f"{r['floor_ratio']:.3f}",
        ]
    )


def against_table(r: dict) -> str:
    return "\n".join(
        [
            f"machine: {machine_line(machine())}",
            "",
            f"the floor (floor_once({r['vehicles']}, {r['duration_s']:g} s): the FDMs and per-vehicle steps in one "
            "process), "
            f"{r['rounds']} rounds in alternation",
            "",
            "| code | floor rtf, each round | median |",
            "| --- | --- | --- |",
            f"| {r['against']} ({r['against_commit']}) | {', '.join(f'{x:.1f}x' for x in r['floor_rtf_against'])} "
            f"| {r['floor_rtf_against_median']:.1f}x |",
            f"| working tree | {', '.join(f'{x:.1f}x' for x in r['floor_rtf_working_tree'])} "
            f"| {r['floor_rtf_working_tree_median']:.1f}x |",
            "",
            f"floor ratio, working tree / {r['against']}: {r['floor_ratio']:.3f} (of the medians); "
            f"round by round {', '.join(f'{x:.2f}' for x in r['floor_ratio_by_round'])}, "
            f"median {r['floor_ratio_median_of_rounds']:.3f}",
        ]
    )


def host_speed(runs: int = 3) -> float:
    """The floor's real-time factor now (median of `runs`): this host's own speed at this
    moment. A shared VM's moves by 2x within an hour, so the bench takes it before each of
    its long sections, and a figure is best read against the floor measured beside it."""
    return _median([floor_once(3) for _ in range(runs)])


def run(
    runs: int = 5,
    sizes=(1, 3, 10, 30),
    rt_sizes=(3, 10, 20),
    rt_duration_s: float = 10.0,
    log=lambda m: print(m, file=sys.stderr, flush=True),
    sweep_flights: int = 24,
    scale_sizes=(40, 60, 100),
    startup_sizes=(3, 30, 100),
    lockstep_big: int = 100,
    scale_pack: int = 10,
    capacity_max: int = 0,
    instructions: bool = False,
) -> dict:
    out: dict = {"machine": machine(), "runs": runs}
    log("3 vehicles, lockstep, through the launcher ...")
    sil3, gnss3, bare3, pairs3, floors3 = [], [], [], [], []
    for _ in range(runs):  # in alternation: each ratio is of flights flown side by side
        floors3.append(floor_once(3))
        sil3.append(sil_once(3))
        gnss3.append(sil_once(3, sensors="gnss"))
        bare3.append(sil_once(3, rrd=False))
        pairs3.append(sil_once(3, pack=0))
    out["rtf_3"] = _median([r["rtf"] for r in sil3])
    out["rtf_3_pairs"] = _median([r["rtf"] for r in pairs3])  # --pack 0: a process pair per vehicle
    out["rtf_3_gnss"] = _median([r["rtf"] for r in gnss3])
    out["gnss_over_truth"] = _median([g["rtf"] / t["rtf"] for t, g in zip(sil3, gnss3, strict=True)])
    out["loop_s_3"] = _median([r["loop_s"] for r in sil3])
    # flight.rrd is written after the flight loop: rtf_3 should not move with it; the whole call does
    out["rtf_3_without_rrd"] = _median([r["rtf"] for r in bare3])
    out["rrd_rtf_ratio"] = _median([a["rtf"] / b["rtf"] for a, b in zip(sil3, bare3, strict=True)])
    out["call_s_3"] = _median([r["call_s"] for r in sil3])
    out["call_s_3_without_rrd"] = _median([r["call_s"] for r in bare3])
    log("the whole command as typed ...")
    out["command_s_3"] = _median([command_once(3) for _ in range(runs)])
    log("the floor: one process, no sockets ...")
    out["floor_rtf_3"] = host_speed(runs)
    # each round's floor over its own SIL flight, flown one after the other: a host whose
    # speed drifts within the run moves both alike
    out["sil_over_floor"] = _median([f / r["rtf"] for f, r in zip(floors3, sil3, strict=True)])
    out["sil_over_floor_of_medians"] = out["floor_rtf_3"] / out["rtf_3"]
    out["rounds_3"] = [{"floor_rtf": f, "rtf": r["rtf"]} for f, r in zip(floors3, sil3, strict=True)]
    out["host_speed"] = {"start": out["floor_rtf_3"]}  # floor_rtf_3 before each long section, and at the end
    best = min(sil3, key=lambda r: abs(r["rtf"] - out["rtf_3"]))["nodes"]
    out["period_breakdown_3"] = {"per_vehicle_in_flight": best, "alone_us": pieces()}
    out["rtf_by_n"], out["cpu_us_by_n"] = {}, {}
    for n in sizes:
        log(f"{n} vehicles, lockstep ...")
        rs = sil3 if n == 3 else [sil_once(n) for _ in range(runs)]
        out["rtf_by_n"][str(n)] = _median([r["rtf"] for r in rs])
        mid = min(rs, key=lambda r: abs(r["rtf"] - out["rtf_by_n"][str(n)]))["nodes"]
        out["cpu_us_by_n"][str(n)] = {"controller": mid["controller_cpu_us"], "sim": mid["sim_cpu_us"]}
    out["without_lanes"] = {}
    for n in sizes[-1:]:
        log(f"{n} vehicles, lockstep, without lanes ...")
        rs = [sil_once(n, use_lanes=False, pack=0) for _ in range(runs)]
        rtf = _median([r["rtf"] for r in rs])
        mid = min(rs, key=lambda r: abs(r["rtf"] - rtf))["nodes"]
        out["without_lanes"][str(n)] = {"rtf": rtf, "controller": mid["controller_cpu_us"], "sim": mid["sim_cpu_us"]}
    out["realtime_by_n"] = {}
    for n in rt_sizes:
        log(f"{n} vehicles, realtime {rt_duration_s:g} s ...")
        rs = [realtime_once(n, rt_duration_s) for _ in range(runs)]
        out["realtime_by_n"][str(n)] = {
            k: _median([r[k] for r in rs]) for k in ("p50_ms", "p99_ms", "max_ms", "missed_share")
        }
        out["realtime_by_n"][str(n)]["worst_missed_share"] = max(r["missed_share"] for r in rs)
    log(f"3 vehicles, realtime {rt_duration_s:g} s, 10,000 commands at the leader ...")
    rs = [realtime_once(3, rt_duration_s, flood=10_000) for _ in range(runs)]
    out["realtime_flood_3"] = {
        k: _median([r[k] for r in rs])
        for k in ("p50_ms", "p99_ms", "max_ms", "missed_share", "commands_sent", "commands_handled")
    }
    out["realtime_flood_3"]["worst_missed_share"] = max(r["missed_share"] for r in rs)
    # Fleets at scale: one run each (a 100-vehicle realtime flight takes most of a minute).
    out["host_speed"]["fleets_at_scale"] = host_speed()
    out["startup_by_n"] = {}
    for n in startup_sizes:
        log(f"start-up, {n} vehicles, warm and cold ...")
        warm, cold = startup_once(n, True), startup_once(n, False)
        out["startup_by_n"][str(n)] = {"warm_s": warm["ready_s"], "cold_s": cold["ready_s"]}
    if lockstep_big:
        log(f"{lockstep_big} vehicles, lockstep {rt_duration_s:g} s ...")
        out["lockstep_big"] = dict(at_scale_once(lockstep_big, rt_duration_s, realtime=False), vehicles=lockstep_big)
        log(f"{lockstep_big} vehicles, lockstep {rt_duration_s:g} s, the whole command ...")
        out["lockstep_big_command"] = {
            "vehicles": lockstep_big,
            "duration_s": rt_duration_s,
            "wall_s": command_once(lockstep_big, rt_duration_s),
        }
        if scale_pack:
            k = -(-lockstep_big // len(lanes.usable_cpus()))  # a pack per CPU: the fewest processes
            log(f"{lockstep_big} vehicles, lockstep {rt_duration_s:g} s, in packs of {k} ...")
            out["lockstep_big_packed"] = dict(
                at_scale_once(lockstep_big, rt_duration_s, realtime=False, pack=k), vehicles=lockstep_big
            )
    out["realtime_at_scale"], out["realtime_at_scale_packed"] = {}, {}
    for n in scale_sizes:
        log(f"{n} vehicles, realtime {rt_duration_s:g} s, warm-started ...")
        out["realtime_at_scale"][str(n)] = at_scale_once(n, rt_duration_s, realtime=True)
        if scale_pack:
            k = min(n, scale_pack)
            log(f"{n} vehicles, realtime {rt_duration_s:g} s, in packs of {k} ...")
            out["realtime_at_scale_packed"][str(n)] = at_scale_once(n, rt_duration_s, realtime=True, pack=k)
    if capacity_max:
        out["host_speed"]["capacity"] = host_speed()
        out["realtime_capacity"] = realtime_capacity(hi=capacity_max, duration_s=rt_duration_s, log=log)
    if sweep_flights:
        out["host_speed"]["sweeps"] = host_speed()
        out["sweep_by_workers"] = {}
        for w in (2, 1):
            log(f"a sweep of {sweep_flights} flights on {w} Dask worker(s) ...")
            out["sweep_by_workers"][str(w)] = sweep_once(sweep_flights, w)
        log(f"a sweep of {sweep_flights} flights on 1 Dask worker with 1 CPU ...")
        out["sweep_by_workers"]["1x1cpu"] = sweep_once(sweep_flights, 1, cpus_per_worker=1)
        two, one, one_cpu = (out["sweep_by_workers"][k] for k in ("2", "1", "1x1cpu"))
        out["sweep_flights_per_s"] = two["flights_per_s"]
        out["sweep_cpu_per_flight_s"] = two["cpu_per_flight_s"]
        # over the same flight's physics and laws alone (the floor: one process, whose wall
        # time is its CPU time) at the host's speed just before: a ratio the host moves less
        floor_s = scenario_mod.load().duration_s / out["host_speed"]["sweeps"]
        out["sweep_cpu_per_flight_over_floor"] = two["cpu_per_flight_s"] / floor_s
        out["sweep_speedup_2_over_1"] = two["flights_per_s"] / one["flights_per_s"]
        out["sweep_speedup_2_over_1_same_cpus"] = two["flights_per_s"] / one_cpu["flights_per_s"]
    out["host_speed"]["end"] = host_speed()
    if instructions:
        log("instructions a vehicle-period: the floor, a lockstep pack, the pieces (valgrind) ...")
        out["instructions"] = dict(instructions_mod.measure(3), pieces=instructions_mod.pieces())
    return out


def capacity_line(c: dict) -> str:
    """The realtime capacity and its model, as the table's row (figure | value)."""
    m = c["model"]
    probes = ", ".join(f"{n}: {'holds' if holds(v) else 'no'}" for n, v in c["probes"].items())
    model = (
        f"the cold FDM alone ({m['fdm_cold_us']:.0f} us x N x {m['control_rate_hz']:g} Hz on {m['cpus']} CPUs) "
        f"would fill them at {m['fdm_bound_vehicles']:.0f}"
        if m.get("fdm_bound_vehicles")
        else "no FDM model"
    )
    at = m.get("cpu_us_per_vehicle_period_at_capacity")
    cpu = f"; CPU {at:.0f} us a vehicle-period there" if at else ""
    if at and m.get("cpu_bound_vehicles"):
        cpu += f", which fills them at {m['cpu_bound_vehicles']:.0f}"
        if m.get("cpu_share_at_capacity"):
            cpu += f" (the fleet that held kept {100 * m['cpu_share_at_capacity']:.0f} % of them busy)"
    host = m.get("host")
    if at and host and m.get("slow_stretch_bound_vehicles"):
        cpu += (
            f", at {m['slow_stretch_bound_vehicles']:.0f} in the host's slower stretches "
            f"(a fixed workload's 90th percentile {host['slow_ratio']:.2f}x its 10th; "
            f"{host['busy_ratio']:.2f}x with every CPU busy)"
        )
    return (
        "realtime_capacity: the largest fleet holding 90 Hz as the launcher flies it (bisection) | "
        f"{c['realtime_capacity']} vehicles (probes {probes}); {model}{cpu}"
    )


def table(r: dict) -> str:
    lines = [
        f"machine: {machine_line(r['machine'])}",
        "",
        f"medians of {r['runs']} runs",
        "",
        "| figure | value |",
        "| --- | --- |",
        "| rtf_3: 3 vehicles, 20 s lockstep "
        + ("as the command line flies them (a pack per CPU)" if "rtf_3_pairs" in r else "as process pairs")
        + f", flight loop | {r['rtf_3']:.1f}x real time ({r['loop_s_3']:.3f} s) |",
        *(
            [f"| rtf_3 as process pairs (`--pack 0`), flown in alternation | {r['rtf_3_pairs']:.1f}x real time |"]
            if "rtf_3_pairs" in r
            else []
        ),
        f"| the whole command as typed (`python -m bridge.launch`: start-up, the flight, the run folder's "
        f"files and figures) | {r['command_s_3']:.2f} s |",
        f"| floor_rtf_3: same FDMs and laws, one process, no sockets | {r['floor_rtf_3']:.1f}x |",
        *(
            [
                f"| rtf_3_gnss: the same flight on GNSS, the EKF in each controller | {r['rtf_3_gnss']:.1f}x real time "
                f"({r['gnss_over_truth']:.2f} of rtf_3, flown in alternation) |"
            ]
            if "rtf_3_gnss" in r
            else []
        ),
        *(
            [
                f"| rtf_3 without flight.rrd (`--no-rrd`), flown in alternation | {r['rtf_3_without_rrd']:.1f}x real "
                f"time (rtf_3 with / without: {r['rrd_rtf_ratio']:.2f}); the whole run() call "
                f"{r['call_s_3']:.2f} s with, {r['call_s_3_without_rrd']:.2f} s without |"
            ]
            if "rrd_rtf_ratio" in r
            else []
        ),
        f"| SIL time / floor time (median of rounds, each floor flown beside its SIL flight) | "
        f"{r['sil_over_floor']:.2f} (of the medians: {r.get('sil_over_floor_of_medians', r['sil_over_floor']):.2f}) |",
    ]
    if r.get("host_speed"):
        when = " / ".join(k.replace("_", " ") for k in r["host_speed"])
        lines.append(
            f"| this host's speed through the run (floor_rtf_3 at {when}) | "
            + " / ".join(f"{v:.1f}x" for v in r["host_speed"].values())
            + " |"
        )
    for n, v in r["rtf_by_n"].items():
        cpu = r.get("cpu_us_by_n", {}).get(n)
        per = (
            f" (CPU per vehicle-period: controller {cpu['controller']:.0f} us, sim {cpu['sim']:.0f} us)" if cpu else ""
        )
        lines.append(f"| lockstep, {n} vehicles | {v:.1f}x real time{per} |")
    for n, v in r.get("without_lanes", {}).items():
        lines.append(
            f"| lockstep, {n} vehicles as process pairs without lanes (`--pack 0 --no-lanes`) | {v['rtf']:.1f}x "
            "real time (CPU per "
            f"vehicle-period: controller {v['controller']:.0f} us, sim {v['sim']:.0f} us) |"
        )
    for n, v in r["realtime_by_n"].items():
        lines.append(
            f"| realtime 90 Hz, {n} vehicles: tick p50 / p99 / max | {v['p50_ms']:.2f} / {v['p99_ms']:.2f} / "
            f"{v['max_ms']:.2f} ms, missed {100 * v['missed_share']:.3f} % (worst run {100 * v['worst_missed_share']:.3f} %) |"
        )
    if "realtime_flood_3" in r:
        v = r["realtime_flood_3"]
        lines.append(
            f"| realtime 90 Hz, 3 vehicles, {v['commands_sent']:.0f} commands at the leader: tick p50 / p99 / max | "
            f"{v['p50_ms']:.2f} / {v['p99_ms']:.2f} / {v['max_ms']:.2f} ms, missed {100 * v['missed_share']:.3f} % "
            f"(worst run {100 * v['worst_missed_share']:.3f} %) |"
        )
    for n, v in r.get("startup_by_n", {}).items():
        lines.append(
            f"| start-up, {n} vehicles: launch to GO | {v['warm_s']:.2f} s warm (its fork server's start "
            f"included), {v['cold_s']:.2f} s cold (`--cold-start`) |"
        )
    for key in ("lockstep_big", "lockstep_big_packed"):
        if key in r:
            v = r[key]
            lines.append(
                f"| lockstep, {v['vehicles']} vehicles, warm-started{_packed(v)} | {v['rtf']:.2f}x real time "
                f"(start-up {v['startup_s']:.2f} s{_cpu(v)}) |"
            )
    if "lockstep_big_command" in r:
        v = r["lockstep_big_command"]
        lines.append(
            f"| the whole command for {v['vehicles']} vehicles, {v['duration_s']:g} s (`python -m bridge.launch "
            f"--vehicles {v['vehicles']} --duration {v['duration_s']:g}`, as typed) | {v['wall_s']:.2f} s |"
        )
    for key in ("realtime_at_scale", "realtime_at_scale_packed"):
        for n, v in r.get(key, {}).items():
            lines.append(
                f"| realtime 90 Hz, {n} vehicles{_packed(v)}: missed / p99 lateness / crashes / leader "
                f"samples lost (unread at the end) | {v['missed_pct']:.2f} % / {v['p99_lateness_ms']:.1f} ms / "
                f"{v['crashes']} / {v['leader_samples_lost']} ({v.get('leader_samples_unread_at_end', '-')}) "
                f"({'holds' if v['ok'] else 'does not hold'}{_cpu(v)}) |"
            )
    if "realtime_capacity" in r:
        lines.append(f"| {capacity_line(r['realtime_capacity'])} |")
    for v in r.get("sweep_by_workers", {}).values():
        on = f" on {v['cpus_per_worker']} CPU" if v.get("cpus_per_worker") else ""
        lines.append(
            f"| sweep of {v['flights']} triangles, {v['workers']} Dask worker(s){on} | "
            f"{v['flights_per_s']:.2f} flights/s, CPU {v['cpu_per_flight_s']:.2f} s per flight |"
        )
    if "sweep_cpu_per_flight_over_floor" in r:
        lines.append(
            f"| sweep, 2 workers: CPU a flight / the floor's time for the same flight | "
            f"{r['sweep_cpu_per_flight_over_floor']:.2f} |"
        )
    if "sweep_speedup_2_over_1" in r:
        lines.append(
            f"| sweep throughput, 2 workers / 1 (a lone worker on every CPU) | {r['sweep_speedup_2_over_1']:.2f} |"
        )
    if "sweep_speedup_2_over_1_same_cpus" in r:
        lines.append(
            f"| sweep throughput, 2 workers / 1, one CPU a worker | {r['sweep_speedup_2_over_1_same_cpus']:.2f} |"
        )
    if "instructions" in r:
        lines.append(f"| {instructions_line(r['instructions'])} |")
    b = r["period_breakdown_3"]
    nodes = b["per_vehicle_in_flight"]
    lines += [
        "",
        "One control period, per vehicle, 3-vehicle lockstep flight (us; node timers are wall time):",
        "",
        "| controller node | us | sim node | us |",
        "| --- | --- | --- | --- |",
    ]
    c_items = list(nodes["controller_us"].items()) + [("CPU", nodes["controller_cpu_us"])]
    s_items = list(nodes["sim_us"].items()) + [("CPU", nodes["sim_cpu_us"])]
    for i in range(max(len(c_items), len(s_items))):
        a = c_items[i] if i < len(c_items) else ("", None)
        s = s_items[i] if i < len(s_items) else ("", None)
        fa = f"{a[1]:.1f}" if a[1] is not None else ""
        fs = f"{s[1]:.1f}" if s[1] is not None else ""
        lines.append(f"| {a[0]} | {fa} | {s[0]} | {fs} |")
    lines += ["", "The same pieces alone (us): " + ", ".join(f"{k} {v:.1f}" for k, v in b["alone_us"].items())]
    if "instructions" in r and r["instructions"].get("pieces"):
        lines += [
            "",
            "The same pieces alone (instructions a call): "
            + ", ".join(f"{k} {v:,}" for k, v in r["instructions"]["pieces"].items()),
        ]
    return "\n".join(lines)


def instructions_line(i: dict) -> str:
    """The instruction counts, as the table's row (figure | value)."""
    return (
        f"instructions a vehicle-period, {i['vehicles']} vehicles (valgrind's count: it does not move with the host's speed) | "
        f"floor {i['floor_per_vehicle_period']:,}, lockstep pack {i['pack_per_vehicle_period']:,} "
        f"(pack / floor {i['pack_over_floor']:.2f})"
    )


def _packed(v: dict) -> str:
    return f", in packs of {v['pack']} (`--pack {v['pack']}`)" if v.get("pack") else ", as process pairs (`--pack 0`)"


def _cpu(v: dict) -> str:
    cpu = v.get("cpu_us_per_vehicle_period")
    return f"; CPU {cpu:.0f} us per vehicle-period" if cpu else ""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bridge.bench", description="Benchmark the SIL.")
    p.add_argument("--json", default=None, help="also write every figure to this JSON file")
    p.add_argument("--runs", type=int, default=5, help="runs of each small figure, whose median is reported")
    p.add_argument("--sizes", default="1,3,10,30", help="lockstep fleet sizes (the last also without lanes)")
    p.add_argument("--rt-sizes", default="3,10,20", help="realtime fleet sizes, process pairs (empty: none)")
    p.add_argument("--rt-duration", type=float, default=10.0, help="flight time of the realtime and large fleets, s")
    p.add_argument("--sweep-flights", type=int, default=24, help="flights of the sweep figures (0: none)")
    p.add_argument("--scale-sizes", default="40,60,100", help="realtime fleets at scale, one run each")
    p.add_argument("--startup-sizes", default="3,30,100", help="fleets whose start-up is timed, warm and cold")
    p.add_argument("--lockstep-big", type=int, default=100, help="the large lockstep fleet (0: none)")
    p.add_argument(
        "--scale-pack",
        type=int,
        default=10,
        help="the realtime fleets at scale again in packs of this many vehicles (--pack; 0: not), and "
        "the large lockstep fleet in a pack per CPU",
    )
    p.add_argument(
        "--capacity-max",
        type=int,
        default=128,
        metavar="N",
        help="find the largest realtime fleet that holds 90 Hz, by bisection up to N vehicles (0: not)",
    )
    p.add_argument(
        "--against",
        default=None,
        metavar="REV",
        help="only compare the floor of git revision REV with the working tree's, alternately (no other figure)",
    )
    p.add_argument("--rounds", type=int, default=4, help="--against: rounds of each")
    p.add_argument(
        "--instructions",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="count instructions a vehicle-period with valgrind (a count that does not move with the host's speed): the floor, a lockstep "
        "pack and the pieces, about 3 minutes (default: when valgrind is on the PATH); with --against, compare "
        "the two floors counted instead of timed",
    )
    a = p.parse_args(argv)
    if a.against:
        try:
            if a.instructions:
                r = against_counted(a.against)
                text = against_counted_table(r)
            else:
                r = against(a.against, a.rounds)
                text = against_table(r)
        except AgainstError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(text)
        if a.json:
            Path(a.json).write_text(json.dumps(r, indent=2) + "\n")
        return 0
    if a.instructions and not instructions_mod.available():
        print("error: --instructions needs valgrind on the PATH", file=sys.stderr)
        return 2
    sizes = [int(x) for x in a.sizes.split(",") if x]
    rt = [int(x) for x in a.rt_sizes.split(",") if x]
    r = run(
        a.runs,
        sizes,
        rt,
        a.rt_duration,
        sweep_flights=a.sweep_flights,
        scale_sizes=[int(x) for x in a.scale_sizes.split(",") if x],
        startup_sizes=[int(x) for x in a.startup_sizes.split(",") if x],
        lockstep_big=a.lockstep_big,
        scale_pack=a.scale_pack,
        capacity_max=a.capacity_max,
        instructions=instructions_mod.available() if a.instructions is None else a.instructions,
    )
    print(table(r))
    if a.json:
        Path(a.json).write_text(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
