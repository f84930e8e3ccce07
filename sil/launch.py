"""Fly a fleet through the SIL: 2N processes (a sim node and a controller node per vehicle).

    python -m bridge.launch --vehicles 3                   # the paper's triangle, lockstep
    python -m bridge.launch --realtime                     # paced at 90 Hz, watch in QGroundControl

Writes a run folder (default runs/<scenario>-<UTC time>/) with scenario.toml,
trajectory.csv, metrics.json, flight.tlog and the paper's figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib
import json
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import tomli_w

from aircraft import model as aircraft_model
from bridge import lanes, netio, overrun, trajectory
from controllers import registry
from controllers.law import Airframe
from controllers.sensors import PROFILES
from nodes.signing import SigningError, load_key
from nodes.simlink import GIVE_UP_S
from sil import aside, fleet_start, fleetfile, live, runfolder
from sil import metrics as fom
from sil import options as options_mod
from sil import scenario as scenario_mod
from sil.fleet import Fleet, NodeFailed
from sil.options import FlightOptions
from sil.spawner import Spawner, SpawnerError

RUNS_DIR = Path("runs")  # run folders go to ./runs/ of wherever the command runs
DEFAULT_REALTIME_GCS, DEFAULT_API_PORT_BASE = options_mod.DEFAULT_REALTIME_GCS, options_mod.DEFAULT_API_PORT_BASE
ON_OVERRUN = options_mod.ON_OVERRUN  # what a realtime flight does when the host falls behind for good
# The scenario's changes the command line and run() take (the rest of run()'s keywords are FlightOptions').
SCENARIO_CHANGES = {  # run()'s keyword -> with_overrides' name
    "vehicles": "vehicles",
    "duration_s": "duration_s",
    "law": "law",
    "vehicle": "vehicle",
    "wind_speed": "wind_speed_m_s",
    "wind_from_deg": "wind_from_deg",
    "turbulence": "turbulence",
    "seed": "seed",
    "link_loss": "link_loss",
    "link_delay_ms": "link_delay_ms",
    "link_duplicate": "link_duplicate",
    "link_reorder": "link_reorder",
    "leader_timeout_s": "leader_timeout_s",
    "motor_failures": "motor_failures",
    "sensors": "sensors",
}
# The command line's default in realtime: a fleet larger than this flies in packs of AUTO_PACK
# (measured on 2 cores, alternated: 16 vehicles hold 90 Hz both ways, as pairs with less
# lateness at twice the CPU; 24 as pairs missed 0.37 % of the ticks in one flight of three
# at 600-760 us a vehicle-period, in packs of 10 none at 240-340 us; 40 pairs do not hold,
# 40 in packs do: docs/performance.md)
AUTO_PACK_ABOVE = 20
AUTO_PACK = 10


class Interrupted(Exception):
    pass


class Overrun(Exception):
    """--on-overrun stop: the host fell behind for good (bridge/overrun.py)."""


@dataclass
class RunResult:
    out: Path
    metrics: dict
    checks: list
    returncode: int
    error: str | None = None


def _interrupt(signum, frame):
    raise Interrupted()


class _Progress:
    def __init__(self, sc, stream=sys.stderr, watch: overrun.OverrunWatch | None = None):
        self.sc, self.stream, self.watch = sc, stream, watch
        self.tty = stream.isatty()
        self.t0 = time.monotonic()
        self.errors: dict[int, float] = {}
        self.t = 0.0
        self._last_print = 0.0
        self._warned = False

    def ticks(self) -> None:
        """A sim node's tick report arrived: the first time the fleet is behind, say so at once."""
        if self.watch is not None and self.watch.behind and not self._warned:
            self._warned = True
            print(("\n" if self.tty else "") + "WARNING: " + self.watch.text(), file=self.stream, flush=True)

    def update(self, node) -> None:
        st = node.status
        self.errors[st["vehicle"]] = st["slot_error_m"]
        self.t = max(self.t, st["t"]) if st["vehicle"] == 1 else self.t
        now = time.monotonic()
        wall = now - self.t0
        rtf = self.t / wall if wall > 0 else 0.0
        line = (
            f"t = {self.t:6.2f} / {self.sc.duration_s:.1f} s   {rtf:6.1f}x real time   "
            f"I_a ~ {sum(self.errors.values()):.3f} m"
        )
        if self.watch is not None and self.watch.behind:
            line += "   BEHIND: " + self.watch.text()
        if self.tty:
            print("\r" + line, end="", file=self.stream, flush=True)
        elif now - self._last_print > 5.0:
            print(line, file=self.stream, flush=True)
            self._last_print = now

    def done(self) -> None:
        if self.tty:
            print(file=self.stream)


def fly(
    sc: scenario_mod.Scenario,
    out: Path,
    opts: FlightOptions,
    *,
    pack: int = 0,
    hosts: list[fleetfile.Host] | None = None,
    spawner=None,
    watch: overrun.OverrunWatch | None = None,
    view: tuple[str, int] | None = None,
) -> tuple[float | None, str | None, float | None]:
    """Start the fleet, fly, stop every process. Returns (flight wall time, error or None,
    start-up wall time: from the call to the fleet's GO).

    In realtime the sim nodes' tick reports feed `watch` while the vehicles fly; with
    on_overrun "stop" the flight ends at its first sustained overrun (bridge/overrun.py).
    tick_load_ms of CPU burnt per sim tick rehearses a slower host.

    A lockstep fleet on loopback flies in lanes (bridge/lanes.py) unless opts.use_lanes is
    False. Vehicle i streams to, and takes commands on, its API port opts.api_base + i - 1.
    With a spawner (sil/spawner.py) the local nodes are forked warm from it instead of
    started cold. pack K > 0 (resolved: not None) flies K vehicles per process
    (sil/pack.py), on one host. `view`: the live view's UDP address (sil/live.py), which
    every vehicle streams its telemetry to as to a ground station."""
    realtime, quiet = opts.realtime, opts.quiet
    started = time.monotonic()
    fleet = Fleet(out, spawner=spawner)
    hosts = hosts or fleetfile.for_fleet(None, sc.vehicles, "127.0.0.1")
    local_fleet = all(netio.is_loopback(h.address) and not h.command for h in hosts)
    # Lanes need every vehicle's inputs upstream of it (a mesh hears both ways): see bridge/lanes.py.
    lane_plan = (
        lanes.Lanes(sc.vehicles)
        if opts.use_lanes and local_fleet and not realtime and sc.topology != "mesh" and not pack
        else None
    )

    progress = _Progress(sc, watch=watch) if not quiet else None
    vehicle_of: dict[int, int] = {}  # id(sim node) -> vehicle

    def ticks(node, n: int, missed: int, late_ms: float, vehicle: int | None = None) -> None:
        if watch is not None:
            watch.report(vehicle or vehicle_of[id(node)], n, missed, late_ms)
            if progress:
                progress.ticks()

    # Ctrl-C stops the fleet in order. Only the main thread may set handlers: a flight flown
    # from another thread (a sweep's Dask worker) is stopped through fleet.stop_all().
    main_thread = threading.current_thread() is threading.main_thread()
    old = {s: signal.signal(s, _interrupt) for s in (signal.SIGINT, signal.SIGTERM)} if main_thread else {}
    wall, error, startup = None, None, None
    try:
        w = fleet_start.Wiring(sc, out, opts, view=view)
        started_fleet = (
            fleet_start.start_packs(fleet, w, pack, hosts[0].address)
            if pack
            else fleet_start.start_nodes(fleet, w, hosts, lane_plan)
        )
        ctrls, t0 = started_fleet.ctrls, started_fleet.go_at
        vehicle_of.update(started_fleet.vehicle_of)
        startup = t0 - started
        if progress:
            progress.t0 = t0
        while not all(c.proc.poll() is not None for c in ctrls):
            fleet.pump(0.1, progress.update if progress else None, ticks)
            fleet.check_alive(may_finish=tuple(ctrls))
            fleet.check_stalls(GIVE_UP_S)
            if opts.on_overrun == "stop" and watch is not None and watch.sustained:
                raise Overrun(watch.stop_text())
        wall = time.monotonic() - t0
        fleet.pump(0.0)
        # one that failed as the loop ended (a pack, whose exit is the fleet's) is named with its reason
        fleet.check_alive(may_finish=tuple(ctrls))
        for c in ctrls:
            if not c.done:
                raise NodeFailed(f"{c.name} exited without finishing its flight")
    except NodeFailed as exc:
        stalled = fleet.stalled()  # a stalled vehicle is the cause, not those that waited for it
        error = stalled[0] if stalled else str(exc)
    except Interrupted:
        error = "interrupted (Ctrl-C)"
    except Overrun as exc:
        error = str(exc)
    finally:
        fleet.stop()
        if lane_plan:
            lane_plan.close()
        for s, h in old.items():
            signal.signal(s, h)
        if progress:
            progress.done()
    return wall, error, startup


def default_pack(vehicles: int, realtime: bool, fleet_file: bool, mesh: bool = False, use_lanes: bool = True) -> int:
    """Vehicles per process when the command line does not say. On this host only (no fleet
    file): in lockstep, one pack per usable CPU (a pack flies its vehicles back to back, with
    no wake-up of another process between a vehicle's sim and its controller; the flight is
    the same to the byte), except a mesh, which a lockstep pack cannot fly, and a fleet told
    not to fly in lanes (`use_lanes` False: process pairs the kernel interleaves, what
    --no-lanes asks for); in realtime, packs of AUTO_PACK for a fleet of more than
    AUTO_PACK_ABOVE. Else 0: a process pair each."""
    if fleet_file or (not realtime and not use_lanes):
        return 0
    if not realtime:
        return 0 if mesh else -(-vehicles // len(lanes.usable_cpus()))
    return AUTO_PACK if vehicles > AUTO_PACK_ABOVE else 0


def default_out(sc: scenario_mod.Scenario) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
    return RUNS_DIR / f"{sc.name}-{stamp}"


def run(
    *,
    scenario: str | Path | scenario_mod.Scenario | None = None,
    out: str | Path | None = None,
    options: FlightOptions | None = None,
    spawner=None,
    **changes,
) -> RunResult:
    """Fly a scenario (a path, a shipped name or a typed Scenario) through the SIL and write
    its run folder (default runs/<name>-<UTC time>/); the launcher's whole job.

    How it is flown is `options` (sil/options.py), any of whose fields may also be given
    here as a keyword; the other keywords change the scenario as the command line's options
    do (SCENARIO_CHANGES: vehicles, duration_s, law, wind_speed, link_loss, ...). With
    warm_start and no spawner given, a fork server of this run's own forks the local nodes
    (the command line's default). pack None: packs of AUTO_PACK for a realtime fleet of
    more than AUTO_PACK_ABOVE vehicles on this host, else a process pair each."""
    unknown = sorted(set(changes) - set(SCENARIO_CHANGES) - set(options_mod.NAMES))
    if unknown:
        raise TypeError(
            f"run() has no keyword {unknown[0]!r}: it takes the scenario's changes ({', '.join(SCENARIO_CHANGES)}) "
            f"and FlightOptions' fields ({', '.join(options_mod.NAMES)})"
        )
    given = {k: v for k, v in changes.items() if k in options_mod.NAMES}
    opts = dataclasses.replace(options or FlightOptions(), **given).check()
    realtime, quiet, pack = opts.realtime, opts.quiet, opts.pack
    sc = (
        scenario
        if isinstance(scenario, scenario_mod.Scenario)
        else scenario_mod.load(scenario or scenario_mod.DEFAULT_SCENARIO)
    )
    overrides = {SCENARIO_CHANGES[k]: v for k, v in changes.items() if k in SCENARIO_CHANGES}
    if "motor_failures" in overrides:
        overrides["motor_failures"] = scenario_mod.motor_failure_options(overrides["motor_failures"] or ())
    sc = scenario_mod.with_overrides(sc, **overrides)
    if pack is None:
        pack = default_pack(sc.vehicles, realtime, opts.fleet_file is not None, sc.topology == "mesh", opts.use_lanes)
        if pack and realtime and not quiet:
            print(
                f"note: {sc.vehicles} vehicles in realtime fly in packs of {pack} (sil/pack.py); "
                "--pack 0 for a process pair each",
                file=sys.stderr,
            )
    if pack and not realtime and sc.topology == "mesh":
        raise scenario_mod.ScenarioError(
            "--pack in lockstep needs every vehicle to hear only vehicles before it; "
            "a mesh hears both ways: fly it unpacked or in realtime"
        )
    if sc.vehicles > 250:
        raise scenario_mod.ScenarioError("vehicles must be at most 250 (MAVLink system ids)")
    netio.parse_gcs(opts.gcs or "none")
    base = opts.api_port_base
    if base is not None and base != 0 and not 1024 <= base <= 65535 - sc.vehicles + 1:
        raise netio.EndpointError(
            f"--api-port-base must be 0 (none) or a port in [1024, {65536 - sc.vehicles}] "
            f"for {sc.vehicles} vehicles, got {base}"
        )
    hosts = fleetfile.for_fleet(fleetfile.load(opts.fleet_file) if opts.fleet_file else None, sc.vehicles, opts.bind)
    if opts.sign_key is not None:
        load_key(opts.sign_key)  # a bad key file is named before anything starts
        opts = dataclasses.replace(opts, sign_key=str(Path(opts.sign_key).resolve()))  # the nodes run elsewhere
    out = runfolder.make(Path(out) if out else default_out(sc))
    with open(out / "scenario.toml", "wb") as fh:
        tomli_w.dump(sc.to_dict(), fh)
    watch = (
        overrun.OverrunWatch(
            sc.vehicles, sc.control_rate_hz, runfolder.REALTIME_MISSED_PCT_MAX, runfolder.REALTIME_P99_MS_MAX
        )
        if realtime
        else None
    )
    own = None
    if opts.warm_start and spawner is None and not any(h.command for h in hosts):
        warming = _warm_figures() if opts.plots and aside.can_fork() else None
        try:
            spawner = own = Spawner()  # one warm interpreter forks every node: 100 vehicles start in seconds
        except SpawnerError as exc:
            print(f"note: {exc}; starting the nodes cold", file=sys.stderr)
        finally:
            if warming is not None:
                warming.join()  # no thread may run when the figures' children are forked
    viewer = None
    try:
        if opts.view:
            viewer = live.LiveView(
                out / "scenario.toml",
                opts.view_port,
                log=out / "live_view.log",
                save=out / live.FILE,
                realtime=opts.realtime,
            )
            print(f"live view: {viewer.url}", file=sys.stderr, flush=True)
        wall, error, startup = fly(
            sc, out, opts, pack=pack, hosts=hosts, spawner=spawner, watch=watch, view=viewer.udp if viewer else None
        )
    finally:
        if own is not None:
            own.close()
        live_view = viewer.finish() if viewer is not None else None
    if startup is not None and own is not None:
        startup += own.started_s  # the fork server this run started is part of its start-up
    traj = runfolder.merge_trajectory(out, sc, write=opts.trajectory)
    # The figures are drawn in two children (Fig. 6 alone takes about as long as the rest)
    # while this process merges the tlogs, computes the metrics and writes the recording:
    # on two CPUs, about half the time of doing them in turn. Where no child can be forked
    # they are drawn here, last, so that a figure that fails leaves the rest written.
    figures: list[aside.Aside] = []
    forking = aside.can_fork()
    ia = trajectory.formation_error(traj)  # I_a(t): the metrics' and, through flown_s, the figures' guard

    def draw() -> None:
        for only in _FIGURE_GROUPS:
            figures.append(aside.start(functools.partial(_draw, out, sc, traj, only), f"drawing {', '.join(only)}"))

    try:
        if opts.plots and forking and runfolder.flown_s(ia) > 0:
            draw()
        if opts.tlog:
            runfolder.merge_tlog(out, sc.vehicles)
        m = runfolder.metrics(out, sc, wall_s=wall, realtime=realtime, gains=_gains(sc), traj=traj, ia=ia)
        m["error"] = error
        m["startup_s"] = startup  # wall time from the launch (its own fork server's start too) to GO; None: never
        m["pack"] = pack  # vehicles per process; 0: a process pair per vehicle
        if watch is not None and m.get("realtime") is not None:
            # when the fleet first fell behind for good, as the launcher saw it while flying
            m["realtime"].update(sustained_overrun=watch.first_sustained, on_overrun=opts.on_overrun)
        m["live_view"] = live_view  # what the live view heard, drew and dropped (sil/live.py); None: no --view
        m["recording"] = None
        if opts.rrd and opts.trajectory and m["flown_s"] > 0:
            m["recording"] = _record(out, sc, json.loads(json.dumps(m, default=_json_default)), traj)
        (out / "metrics.json").write_text(json.dumps(m, indent=2, sort_keys=True, default=_json_default) + "\n")
        if opts.plots and not forking and m["flown_s"] > 0:
            draw()
        for f in figures:
            f.wait()
    finally:
        for f in figures:
            f.stop()  # only if it still runs: this process is failing or interrupted
    checks = runfolder.check(m, sc.expect)
    rc = 1 if error else 0
    return RunResult(out, m, checks, rc, error)


_FIGURE_GROUPS = (("time_response.png",), ("xy.png", "formation_error.png", "estimate_xy.png"))


# What the figures' children would each import (about 0.3 s of CPU a child, the font cache
# included): matplotlib's backend-neutral modules, which select no backend (sil/plots.py does
# that, in the child, where it draws)
_FIGURE_MODULES = (
    "matplotlib",
    "matplotlib.figure",
    "matplotlib.collections",
    "matplotlib.font_manager",
    "matplotlib.backends.backend_agg",
)


def _warm_figures() -> threading.Thread:
    """Import _FIGURE_MODULES in a thread while this process waits for its fork server (an
    interpreter of its own, on another CPU), so that the figures' children fork with them.
    The caller joins it before anything is forked from here."""

    def load() -> None:
        for name in _FIGURE_MODULES:
            try:
                importlib.import_module(name)
            except Exception:  # the child that draws imports it again, and names what fails
                return

    warming = threading.Thread(target=load, name="warm-figures", daemon=True)
    warming.start()
    return warming


def _record(out: Path, sc: scenario_mod.Scenario, m: dict, traj: dict) -> str:
    """The run folder's recording (sil/recording.py), written beside the figures in a child
    of its own where one can be forked: metrics.json's `recording`, its file's name, or
    what is missing to write one and how to get it."""
    from sil import recording

    if not aside.can_fork():  # here, then, as it is: _record_here's import finder is a child's alone
        try:
            return recording.write(out, sc, m, traj).name
        except recording.RecordingUnavailable as exc:
            return str(exc)
    (out / recording.FILE).unlink(missing_ok=True)
    aside.start(functools.partial(_record_here, out, sc, m, traj), "writing the recording").wait()
    return recording.FILE if (out / recording.FILE).exists() else recording.UNAVAILABLE


def _record_here(out: Path, sc: scenario_mod.Scenario, m: dict, traj: dict) -> None:
    """recording.write() in a forked child that does nothing else; no rerun-sdk: no file."""
    from sil import recording

    if "pandas" not in sys.modules:
        # pyarrow imports pandas, where it is installed, the first time it converts a list
        # (rerun's ViewCoordinates is one): 0.6-0.8 s of CPU for nothing a recording holds.
        # Refused here, in this child alone, which exits once the file is written.
        sys.meta_path.insert(0, _NoPandas())
    try:
        recording.write(out, sc, m, traj)
    except recording.RecordingUnavailable:
        pass  # the launcher finds no file, and says what is missing


class _NoPandas:
    """An import finder that refuses pandas, as if it were not installed."""

    def find_spec(self, name: str, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


def _draw(out: Path, sc: scenario_mod.Scenario, traj: dict, only: tuple[str, ...]) -> None:
    """Those of the run folder's figures (sil/plots.py), from the trajectory's columns in memory."""
    from sil import plots as plots_mod

    plots_mod.run_folder(
        out,
        traj,
        band_m=sc.settle_band_m,
        formation=sc.formation_model,
        events=runfolder.scenario_events(sc),
        only=only,
    )


def _gains(sc: scenario_mod.Scenario) -> dict | None:
    """The leader's law gains, for laws that have the paper's (None for others)."""
    law = registry.build(sc.law, sc.law_params_dict, Airframe.from_model(aircraft_model.load(sc.airframe(1))))
    gains = getattr(law, "gains", None)
    as_dict = getattr(gains, "as_dict", None)
    return as_dict() if as_dict is not None else None


def _json_default(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    raise TypeError(type(o))


def _steady_note(m: dict) -> str:
    """A warning when the steady error's window (the flight's last steady_window_s) starts
    before the formation settled: the figure is then the approach's, not the formation's."""
    window, settle, flown = m.get("steady_window_s"), m.get("settle_time_s"), m["flown_s"]
    if window is None or settle is None or flown - window >= settle:
        return ""
    return (
        f"\n  (the steady error's window, the last {window:g} s, starts before the formation settled: "
        f"fly longer than {settle + window:.1f} s for the formation's own figure)"
    )


SUMMARY_VEHICLES = 12  # rows of the summary's per-vehicle table at most


def summary(res: RunResult) -> str:
    m = res.metrics
    lines = [f"run folder: {res.out}"]
    rec = m.get("recording")
    if rec == "flight.rrd":
        lines.append(f"  watch it: python -m analysis.view {res.out}   (--web: in a browser)")
    elif rec:
        lines.append(f"  {rec}")
    lv = m.get("live_view")
    if lv:
        lines.append(f"  {live.summary(lv)}")
    if res.error:
        lines.append(f"FLIGHT FAILED: {res.error}")
    if not m["flown_s"]:
        return "\n".join(lines + ["  nothing was flown"])
    settle = "never" if m["settle_time_s"] is None else f"{m['settle_time_s']:.2f} s"
    rtf = "-" if not m["realtime_factor"] else f"{m['realtime_factor']:.1f}x"
    lines += [
        f"  {m['vehicles']} vehicles, law {m['law']}, {m['mode']}"
        + (f" in packs of {m['pack']}" if m.get("pack") else "")
        + f", flew {m['flown_s']:.2f} of {m['duration_s']} s "
        f"({rtf} real time)",
        f"  steady error {m['steady_error_m']:.4f} m   settle time {settle} (band {m['settle_band_m']} m)"
        + _steady_note(m),
        f"  max tilt {m['max_tilt_deg']:.1f} deg   thrust {m['thrust_min_n']:.1f}..{m['thrust_max_n']:.1f} N   "
        f"link loss {m['link_loss_total']}"
        + (
            f" ({m['link_in_flight_at_end_total']} unread as receivers stopped)"
            if m.get("link_in_flight_at_end_total")
            else ""
        ),
    ]
    rt = m.get("realtime")
    if rt is not None and not rt["ok"] and rt["missed_pct"] is not None:
        lines.append(
            f"  WARNING: this host could not hold {m['control_rate_hz']:g} Hz for {m['vehicles']} vehicles: p99 lateness "
            f"{rt['p99_lateness_ms']:.1f} ms, {rt['missed_pct']:.2f} % of ticks missed (max "
            f"{rt['max_lateness_ms']:.0f} ms late); the flight is not what the laws would do on time. "
            + (
                "Try lockstep (no --realtime), or fewer vehicles"
                if m.get("pack")
                else "Try packs (--pack K: docs/performance.md), lockstep (no --realtime), or fewer vehicles"
            )
        )
    for f in m.get("motor_failures", []):
        lines.append(f"  MOTOR FAILURE: {runfolder.motor_text(f)}")
    crashes = m.get("crashes", [])
    for c in crashes[:10]:
        lines.append(f"  CRASH: vehicle {c['vehicle']} at t = {c['t_s']:.2f} s: {c['why']}")
    if len(crashes) > 10:
        lines.append(f"  ... and {len(crashes) - 10} more crashes (metrics.json: crashes)")
    per_vehicle = m.get("per_vehicle", [])
    keep = set(fom.furthest_from_slots({v["vehicle"]: v["final_slot_error_m"] for v in per_vehicle}, SUMMARY_VEHICLES))
    shown = [v for v in per_vehicle if v["vehicle"] in keep]
    if len(shown) < len(per_vehicle):
        lines.append(
            f"  the leader and the {len(shown) - 1} of {len(per_vehicle) - 1} followers furthest from their "
            "slots (metrics.json: per_vehicle has every vehicle)"
        )
    lines.append("  vehicle  final slot error  max tilt  thrust range")
    for v in shown:
        lines.append(
            f"  {v['vehicle']:>7}  {v['final_slot_error_m']:>13.4f} m  {v['max_tilt_deg']:>6.1f} deg"
            f"  {v['thrust_min_n']:.1f}..{v['thrust_max_n']:.1f} N"
        )
    for name, text, ok in res.checks:
        lines.append(f"  [{'pass' if ok else 'FAIL'}] {name}: {text}")
    return "\n".join(lines)


def parser() -> argparse.ArgumentParser:
    """The command line (docs/reference.md's option table is rendered from it)."""
    p = argparse.ArgumentParser(prog="python -m bridge.launch", description=__doc__.splitlines()[0])
    p.add_argument("--vehicles", type=int, default=None, help="fleet size (default: the scenario's, 3)")
    p.add_argument(
        "--scenario",
        default=None,
        help=f"a scenario TOML, or a shipped one by name: {', '.join(scenario_mod.shipped())} (default paper_triangle)",
    )
    p.add_argument("--duration", type=float, default=None, help="flight time, s")
    p.add_argument(
        "--law",
        default=None,
        metavar="LAW",
        help=f"position law: {', '.join(registry.names())}, or module:Class (default: the scenario's)",
    )
    p.add_argument(
        "--vehicle",
        default=None,
        metavar="AIRFRAME",
        help=f"airframe of the whole fleet: {', '.join(aircraft_model.airframes())} (default: the scenario's)",
    )
    p.add_argument(
        "--aircraft-path",
        default=None,
        metavar="DIR[:DIR...]",
        help="folders searched for airframes (<name>/<name>.xml and control.toml) before the shipped "
        f"aircraft/, in front of ${aircraft_model.PATH_VARIABLE}'s",
    )
    p.add_argument("--wind", type=float, default=None, help="wind speed, m/s")
    p.add_argument(
        "--wind-from", type=float, default=None, help="direction the wind blows from, deg clockwise from north"
    )
    p.add_argument(
        "--turbulence",
        choices=("none", "light", "moderate", "severe"),
        default=None,
        help="JSBSim's Tustin turbulence (MIL-F-8785C), seeded by --seed",
    )
    p.add_argument("--realtime", action="store_true", help="pace to the wall clock at the control rate")
    p.add_argument(
        "--on-overrun",
        choices=ON_OVERRUN,
        default="warn",
        help="realtime: when the host falls behind for good (a sim node missing over 10 %% of its "
        "ticks for 1 s), warn (default) or stop the flight there, cleanly",
    )
    p.add_argument(
        "--tick-load-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="realtime: burn MS of CPU in each sim node after each tick, to rehearse a slower host",
    )
    p.add_argument(
        "--pack",
        type=int,
        default=None,
        metavar="K",
        help="fly K vehicles per process, each still behind its own X-Plane socket and "
        "MAVLink system id (sil/pack.py; fewer processes, for large fleets); 0: a process "
        "pair per vehicle, as in the paper. Default: in lockstep, one pack per CPU (a mesh: "
        f"0); in realtime, packs of {AUTO_PACK} for a fleet of more than {AUTO_PACK_ABOVE}, else 0",
    )
    p.add_argument(
        "--gcs",
        default=None,
        help="ground station endpoint udpout:HOST:PORT, or none "
        f"(default: {DEFAULT_REALTIME_GCS} in realtime, none in lockstep)",
    )
    p.add_argument(
        "--api-port-base",
        type=int,
        default=None,
        metavar="N",
        help="vehicle i's own MAVLink port (MAVSDK, pymavlink scripts) is N + i - 1; 0: none "
        f"(default: {DEFAULT_API_PORT_BASE} in realtime, none in lockstep)",
    )
    p.add_argument("--seed", type=int, default=None, help="seeds turbulence, link faults and sensor noise")
    p.add_argument(
        "--sensors",
        choices=tuple(PROFILES),
        default=None,
        help="the vehicles' sensors (docs/sensors.md): truth (the exact state), mocap, rtk or gnss, flown on the EKF",
    )
    p.add_argument("--link-loss", type=float, default=None, help="leader links: probability a datagram is lost")
    p.add_argument("--link-delay-ms", type=float, default=None, help="leader links: added latency, ms")
    p.add_argument("--link-dup", type=float, default=None, help="leader links: probability a datagram arrives twice")
    p.add_argument("--link-reorder", type=float, default=None, help="leader links: probability it is overtaken")
    p.add_argument(
        "--leader-timeout",
        type=float,
        default=None,
        help="follower failsafe: leader data older than this (s) is lost; 0 disables (default 0.5)",
    )
    p.add_argument("--out", default=None, help="run folder (default runs/<scenario>-<UTC time>/)")
    p.add_argument("--no-plots", action="store_true", help="draw no figures into the run folder")
    p.add_argument("--no-tlog", action="store_true", help="write no MAVLink log (flight.tlog): a little less CPU")
    p.add_argument(
        "--no-rrd", action="store_true", help="write no Rerun recording (flight.rrd; `python -m analysis.view RUN`)"
    )
    p.add_argument(
        "--view",
        action="store_true",
        help="watch the flight as it flies in Rerun's viewer: the native one where there is a display, "
        "else the web viewer on loopback, its address printed (needs the view extra: rerun-sdk)",
    )
    p.add_argument(
        "--view-port", type=int, default=9090, metavar="N", help="--view: the web viewer's HTTP port (0: any free one)"
    )
    p.add_argument("--check", action="store_true", help="exit 1 when a threshold of the scenario's [expect] fails")
    p.add_argument(
        "--sign-key",
        default=None,
        help="sign MAVLink 2 on the inter-vehicle and GCS links: a 32-byte key file or a passphrase file",
    )
    p.add_argument("--bind", default="127.0.0.1", help="address the nodes bind (default loopback only)")
    p.add_argument(
        "--motor-failure",
        action="append",
        default=[],
        metavar="V:R@T",
        help="vehicle V's rotor R gives no thrust from T s on (as [[events]] motor_failure); may be repeated",
    )
    p.add_argument("--fleet", default=None, help="fleet file: a host (address, command) per vehicle")
    p.add_argument(
        "--cold-start",
        action="store_true",
        help="start each node as a fresh interpreter instead of forking it warm from a fork server "
        "(sil/spawner.py; slower to start, the same flight)",
    )
    p.add_argument(
        "--no-lanes",
        action="store_true",
        help="lockstep: fly process pairs (unless --pack says otherwise) and let the kernel interleave "
        "the nodes period by period instead of giving each vehicle its CPU for a batch of periods "
        "(slower; the same flight)",
    )
    return p


def options_from(a: argparse.Namespace) -> FlightOptions:
    """The command line's FlightOptions: one field for each of its options of how to fly."""
    return FlightOptions(
        realtime=a.realtime,
        gcs=a.gcs,
        api_port_base=a.api_port_base,
        sign_key=a.sign_key,
        bind=a.bind,
        fleet_file=a.fleet,
        use_lanes=not a.no_lanes,
        on_overrun=a.on_overrun,
        tick_load_ms=a.tick_load_ms,
        warm_start=not a.cold_start,
        pack=a.pack,
        tlog=not a.no_tlog,
        rrd=not a.no_rrd,
        view=a.view,
        view_port=a.view_port,
        plots=not a.no_plots,
        quiet=False,
    )


def scenario_changes_from(a: argparse.Namespace) -> dict:
    """The command line's changes to the scenario (run()'s SCENARIO_CHANGES keywords)."""
    return dict(
        vehicles=a.vehicles,
        duration_s=a.duration,
        law=a.law,
        vehicle=a.vehicle,
        wind_speed=a.wind,
        wind_from_deg=a.wind_from,
        turbulence=a.turbulence,
        seed=a.seed,
        link_loss=a.link_loss,
        link_delay_ms=a.link_delay_ms,
        link_duplicate=a.link_dup,
        link_reorder=a.link_reorder,
        leader_timeout_s=a.leader_timeout,
        motor_failures=a.motor_failure,
        sensors=a.sensors,
    )


def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    try:
        if a.aircraft_path:
            aircraft_model.use_path(a.aircraft_path)  # in the environment: every node started finds them too
        res = run(scenario=a.scenario, out=a.out, options=options_from(a), **scenario_changes_from(a))
    except (
        scenario_mod.ScenarioError,
        netio.EndpointError,
        SigningError,
        runfolder.RunFolderError,
        aircraft_model.ModelError,
        live.LiveViewError,
    ) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(summary(res))
    if res.returncode:
        return res.returncode
    if a.check and not all(ok for _, _, ok in res.checks):
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
