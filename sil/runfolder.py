"""A run folder's merged outputs: trajectory.csv, flight.tlog, metrics.json.

Each node writes its own files as it flies (written out every 64 periods and when it stops,
nodes/controller.py); merging them here also works on the files of an interrupted flight,
up to the moment it stopped.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from aircraft import model as aircraft_model
from bridge import stamps, tlog, trajectory
from sil import metrics as fom


class RunFolderError(ValueError):
    """A run folder cannot be made where it was asked for; the message names it and why."""


def make(folder: Path) -> Path:
    """`folder` made (with its parents) if it is not there; RunFolderError if a file is in the
    way or the system refuses, naming it as every command gives it: --out."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise RunFolderError(f"--out {folder}: a file of that name is in the way; give a folder") from None
    except OSError as exc:
        raise RunFolderError(f"--out {folder}: cannot make the folder ({exc.strerror})") from None
    return folder


def merge_trajectory(run: Path, sc, write: bool = True) -> dict[str, np.ndarray]:
    """vehicle<i>.rows -> trajectory.csv, rows ordered by (time, vehicle); complete records
    only; write False: no trajectory.csv (a flight whose run folder is not kept, a sweep's).

    Returns the file's columns as trajectory.read() gives them back, without reading it
    (round(x, 6) is float("%.6f" % x), both correctly rounded to six decimals; an empty
    cell is NaN), so that the recording and the figures need not parse the file again;
    with write False, only the columns metrics() reads (trajectory.METRIC_COLUMNS). With
    sensors, also each row's estimation_error_m and nees."""
    rows = []
    rotors = {i: len(aircraft_model.load(sc.airframe(i)).rotors) for i in range(1, sc.vehicles + 1)}
    width = aircraft_model.most_rotors(sc.airframes)
    for i in range(1, sc.vehicles + 1):
        path = run / f"vehicle{i}.rows"
        if path.exists():
            rows += [(r[0], i, r) for r in trajectory.read_rows(path, rotors[i])]
    rows.sort()  # by (time, vehicle): no two rows share both
    estimates = {i: trajectory.read_est(run / f"vehicle{i}.est") for i in rotors if (run / f"vehicle{i}.est").exists()}
    formation = sc.formation_model
    columns: tuple[str, ...] = trajectory.METRIC_COLUMNS
    leaders, t, leader = [], None, None
    for r in rows:
        if r[0] != t:  # the vehicles' rows of one period share the leader's point
            t, leader = r[0], formation.leader(r[0])
        leaders.append(leader)
    est = [estimates[r[1]].get(r[0]) if r[1] in estimates else None for r in rows] if estimates else None
    if write:
        derived = [
            trajectory.derive(r[2], formation, width, p, _position(est, n))
            for n, (r, p) in enumerate(zip(rows, leaders, strict=True))
        ]
        lines, data = trajectory.written(derived)
        with open(run / "trajectory.csv", "w") as fh:
            fh.write(trajectory.header(width))
            fh.write(lines or "")
        columns = trajectory.columns(width)
    else:
        values = [trajectory.derive_metric_columns(r[2], formation, p) for r, p in zip(rows, leaders, strict=True)]
        _, data = trajectory.written(values, text=False)
    data = data.reshape(-1, len(columns))
    out = {c: data[:, n] for n, c in enumerate(columns)}
    if est is not None:  # what each vehicle knew: its estimate's error and NEES, NaN where none
        nan = (math.nan,) * 4
        known = np.array([x if x is not None else nan for x in est], dtype=float).reshape(-1, 4)
        true_r = np.array([row[2][2:5] for row in rows], dtype=float).reshape(-1, 3)
        out["estimation_error_m"] = np.linalg.norm(known[:, :3] - true_r, axis=1)
        out["nees"] = known[:, 3]
    return out


def flown_s(ia: tuple[np.ndarray, np.ndarray]) -> float:
    """How far the fleet flew (s), metrics.json's flown_s: the last time every vehicle has
    a row at, from trajectory.formation_error's (t, I_a)."""
    t = ia[0]
    return float(t[-1]) if len(t) else 0.0


def _position(est: list | None, n: int) -> tuple | None:
    """Row n's estimated position, or None (no estimate)."""
    if est is None or est[n] is None:
        return None
    return tuple(est[n][:3])


def merge_tlog(run: Path, vehicles: int) -> int:
    return tlog.merge([run / f"vehicle{i}.tlog" for i in range(1, vehicles + 1)], run / "flight.tlog")


def _load(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _latency_ms(send_us: dict[int, int], recv_us: dict[int, int]) -> float | None:
    """The largest receipt-minus-send of the frames both ends stamped (frame -> whole us, the
    reports' stamps unpacked: bridge/stamps.py), in ms."""
    common = send_us.keys() & recv_us.keys()
    if not common:
        return None
    return 1e-3 * max([recv_us[k] - send_us[k] for k in common])


def link_name(a: int, b: int) -> str:
    """The vehicle link from vehicle a to vehicle b, as metrics.json names it."""
    return f"{'leader' if a == 1 else f'vehicle{a}'}->vehicle{b}"


def loss_by_second(sent: dict[int, int], rx: dict, rate_hz: float) -> list[float] | None:
    """A vehicle link's loss over the flight: for each second, the share of the samples sent
    in it that never reached the receiving vehicle's step (the network's loss and the
    scenario's [links] faults alike), from the sender's frames sent (its `send_us`
    unpacked) and the receiver's frames delivered; None when a report lacks them."""
    got = rx.get("delivered_frames")
    if got is None or not sent:
        return None
    frames = np.array(sorted(sent))
    lost = ~np.isin(frames, np.array(got, dtype=frames.dtype))
    bins = frames // max(1, int(round(rate_hz)))  # frames -> the second they fall in
    n = np.bincount(bins)
    share = np.bincount(bins, weights=lost) / np.maximum(n, 1)
    return [round(float(x), 6) for x in share]


def links(run: Path, sc, realtime: bool = False, reports: tuple[list, list] | None = None) -> list[dict]:
    """Per link: sent, received, lost and max latency, from the counters at both ends; a
    vehicle link for every pair the topology joins ("leader->vehicle2", "vehicle2->vehicle3").

    In realtime the nodes stop on their own clocks: samples sent after the last one the
    receiver got, as it stopped, are `in_flight_at_end`, not lost. `reports`: the run's
    (controller reports, sim reports) of vehicles 1..n, when already loaded."""
    vehicles = sc.vehicles
    ctrl_list, sim_list = reports if reports is not None else _reports(run, vehicles)
    ctrl, sims = dict(enumerate(ctrl_list, start=1)), dict(enumerate(sim_list, start=1))
    out = []
    for a in range(1, vehicles + 1):
        src = ctrl.get(a)
        tx = src["links"]["vehicle_out"] if src else None
        send_us = stamps.unpack(tx.get("send_us", {})) if tx else {}  # once: the leader's, for every follower
        for b in sc.heard_by(a):
            dst = ctrl.get(b)
            rx = dst["links"]["vehicle_in"].get(str(a)) if dst else None
            recv_us = stamps.unpack(rx.get("recv_us", {})) if rx else {}
            sent = tx["sent"] if tx else None
            rec = rx["received"] if rx else None
            lost = None if sent is None or rec is None else sent - rec
            tail = _in_flight_at_end(send_us, recv_us) if realtime and lost and tx and rx else 0
            out.append(
                {
                    "link": link_name(a, b),
                    "kind": "mavlink LOCAL_POSITION_NED",
                    "sent": sent,
                    "received": rec,
                    "lost": None if lost is None else lost - tail,
                    "in_flight_at_end": tail,
                    "injected_loss": rx.get("injected_loss", 0) if rx else 0,
                    "delivered": rx.get("delivered") if rx else None,
                    "max_latency_ms": _latency_ms(send_us, recv_us) if tx and rx else None,
                    "loss_by_s": loss_by_second(send_us, rx, sc.control_rate_hz) if tx and rx else None,
                }
            )
    for i in range(1, vehicles + 1):
        c, s = ctrl.get(i), sims.get(i)
        c_link = c["links"]["sim"] if c else None
        s_link = next(iter(s["links"].values()), None) if s and s["links"] else None
        for name, from_link, to_link, sa, rb in (
            (f"controller{i}->sim{i}", c_link, s_link, "send_us", "recv_us"),
            (f"sim{i}->controller{i}", s_link, c_link, "send_us", "recv_us"),
        ):
            sent = from_link["sent"] if from_link else None
            rec = to_link["received"] if to_link else None
            injected = (
                (c_link or {}).get("injected_loss", 0) if name.startswith("sim") else (s or {}).get("injected_loss", 0)
            )
            out.append(
                {
                    "link": name,
                    "kind": "x-plane DATA",
                    "sent": sent,
                    "received": rec,
                    "lost": None if sent is None or rec is None else sent - rec,
                    "injected_loss": injected,
                    "max_latency_ms": _latency_ms(stamps.unpack(from_link[sa]), stamps.unpack(to_link[rb]))
                    if from_link and to_link
                    else None,
                }
            )
    return out


def _reports(run: Path, vehicles: int) -> tuple[list, list]:
    """The controllers' and the sim nodes' reports of vehicles 1..n (None where missing)."""
    return (
        [_load(run / f"vehicle{i}.json") for i in range(1, vehicles + 1)],
        [_load(run / f"sim{i}.json") for i in range(1, vehicles + 1)],
    )


# metrics.json's keys (unit, meaning): docs/reference.md's table is rendered from these
# (python -m analysis.docref), and a test holds them to what a flight writes.
METRIC_DOCS: dict[str, tuple[str, str]] = {
    "steady_error_m": (
        "m",
        "I_a (Eq. 32: the sum of every vehicle's distance from its slot), its largest value over "
        "the last `steady_window_s`",
    ),
    "settle_time_s": ("s", "when I_a last entered `settle_band_m` for good; null: never"),
    "settle_band_m": ("m", "the scenario's"),
    "steady_window_s": ("s", "the scenario's"),
    "vehicles": ("", "the fleet's size"),
    "airframes": ("", "each vehicle's airframe, in order"),
    "duration_s": ("s", "the scenario's flight length"),
    "flown_s": ("s", "the simulated time the flight reached (less than duration_s when it failed)"),
    "law": ("", "the law's name or `module:Class`"),
    "law_params": ("", "the [law] table's own keys"),
    "gains": ("", "k1..k4, ki of the paper's laws (Eqs. 24-28); null for a law without them"),
    "mode": ("", '"lockstep" or "realtime"'),
    "seed": ("", "the scenario's seed"),
    "control_rate_hz": ("Hz", "the controllers' rate"),
    "wind": ("m/s, deg", "`speed_m_s`, `from_deg`, `turbulence` as flown"),
    "max_tilt_deg": ("deg", "the largest tilt of any vehicle"),
    "thrust_min_n": ("N", "the smallest thrust command of any vehicle"),
    "thrust_max_n": ("N", "the largest thrust command of any vehicle"),
    "wall_s": ("s", "wall time of the flight loop, GO to the last controller's end"),
    "realtime_factor": ("", "flown_s / wall_s"),
    "startup_s": ("s", "wall time from the launch to GO (a fork server's start included); null: never"),
    "pack": ("", "vehicles per process; 0: a process pair per vehicle"),
    "error": ("", "why the flight failed, in one line; null when it did not"),
    "recording": (
        "",
        "`flight.rrd` when the run folder has its Rerun recording; otherwise why not and how to get it "
        "(null: --no-rrd, or nothing flown)",
    ),
    "live_view": (
        "",
        "--view: what the live view heard and drew: `datagrams`, `messages`, `dropped` (datagrams the "
        "kernel dropped when the viewer fell behind), `frames` drawn, `superseded` (fleet frames a newer "
        "one replaced before it was drawn); null without --view",
    ),
    "complete": ("", "true when every controller flew to the end"),
    "links": (
        "",
        "one entry per vehicle link and per sim link: `link`, `kind`, `sent`, `received`, `lost` "
        "(sent but never received: the network's loss), `injected_loss` (received, then dropped by "
        "the scenario's [links] faults), `delivered`, `max_latency_ms`, `in_flight_at_end`; a vehicle "
        "link's `loss_by_s`: for each second of the flight, the share of its samples that never reached "
        "the receiving vehicle's step (the network's loss and the faults alike)",
    ),
    "link_loss_total": ("", "the vehicle links' `lost`, summed (the network's loss, not the injected faults)"),
    "link_in_flight_at_end_total": ("", "realtime: samples a receiver never got because it had stopped first"),
    "faults": ("", "each controller's counts of what its transports refused or repaired"),
    "sim_faults": ("", "each sim node's counts of the same"),
    "events": (
        "",
        "what happened, in time order: the scenario's [[events]] (with the period that took them), "
        "commands and their results, parameters, modes, leader lost and regained, motor failures "
        "detected, crashes, and the sensor faults as the sensor models took them (`gnss_outage`, "
        "`imu_bias_step`, `gnss_jump`, each with its vehicle)",
    ),
    "crashes": ("", "every crash: `t_s`, `vehicle`, `why`; a contact between two vehicles names the other as `with`"),
    "motor_failures": (
        "",
        "each injected motor failure: `vehicle`, `rotor`, `t_s`, `detected_s`, `after_s`, "
        "`reallocated`, and the vehicle's flight after it (`max_slot_error_after_m`, "
        "`max_tilt_after_deg`, `min_height_after_m`, `back_in_band_s`)",
    ),
    "leader_timeout_s": ("s", "the scenario's [links] leader_timeout_s"),
    "topology": ("", "the scenario's [topology] kind"),
    "min_separation_m": ("m", "the closest two vehicles came (3-D, between centres); null for one vehicle"),
    "min_separation_pair": ("", "which two"),
    "min_separation_t_s": ("s", "when"),
    "per_vehicle": (
        "m, deg, N",
        "one entry per vehicle: `vehicle`, `final_slot_error_m`, `steady_slot_error_m`, "
        "`peak_slot_error_m`, `max_tilt_deg`, `thrust_min_n`, `thrust_max_n`; with sensors also "
        "`estimation_error_rms_m`, `estimation_error_max_m`, `nees_mean` and `nees_at_s` (the NEES at "
        "each whole second)",
    ),
    "sensors": ("", "the scenario's [sensors] table as flown (`profile`, and any overrides)"),
    "estimator": ("", "the estimator flown: `truth` (none: the laws read the true state), `ekf`, or module:Class"),
    "estimation_error_rms_m": (
        "m",
        "with sensors: the rms over every vehicle and period of |estimated - true position|; absent for truth",
    ),
    "estimation_error_max_m": ("m", "with sensors: the largest |estimated - true position|"),
    "nees": (
        "",
        "with sensors: the position estimate's normalised estimation error squared, e^T P^-1 e: "
        "`dof` (3), `mean` over every vehicle and period, `inside_95_fraction` of the samples "
        "within `band_95_one_sample` (the chi-square 95 % band of one sample)",
    ),
    "tick_lateness_ms": ("ms", "realtime only: each sim node's tick lateness (p50, p99, max)"),
    "realtime": (
        "%, ms",
        "realtime only: `missed_pct`, `p99_lateness_ms`, `max_lateness_ms`, `ok` against `limits`, "
        "`ticks`, `sustained_overrun` (when and which node fell behind for good; null: never) and "
        "`on_overrun`",
    ),
}
REALTIME_ONLY = ("tick_lateness_ms", "realtime")
SENSING_ONLY = ("estimation_error_rms_m", "estimation_error_max_m", "nees")  # with sensors (not the truth profile)


def metrics(
    run: Path,
    sc,
    *,
    wall_s: float | None,
    realtime: bool,
    gains: dict | None,
    traj: dict[str, np.ndarray] | None = None,
    ia: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict:
    """metrics.json's figures; `traj`: the columns merge_trajectory returned (the values of
    the run folder's trajectory.csv, which is read when it is not given); `ia`:
    trajectory.formation_error(traj), when the caller has it already."""
    if traj is None:
        traj = trajectory.read(run / "trajectory.csv")
    t, i_a = ia if ia is not None else trajectory.formation_error(traj)
    m = fom.summary(t, i_a, sc.settle_band_m, sc.steady_window_s)
    flown = flown_s((t, i_a))
    reports, sims = _reports(run, sc.vehicles)
    ls = links(run, sc, realtime, (reports, sims))
    lost = [x["lost"] for x in ls if x["lost"] is not None]
    m.update(
        {
            "vehicles": sc.vehicles,
            "airframes": list(sc.airframes),
            "duration_s": sc.duration_s,
            "flown_s": flown,
            "law": sc.law,
            "law_params": sc.law_params_dict,
            "gains": gains,
            "mode": "realtime" if realtime else "lockstep",
            "seed": sc.seed,
            "control_rate_hz": sc.control_rate_hz,
            "wind": {"speed_m_s": sc.wind.speed_m_s, "from_deg": sc.wind.from_deg, "turbulence": sc.wind.turbulence},
            "max_tilt_deg": float(np.max(traj["tilt_deg"])) if len(t) else None,
            "thrust_min_n": float(np.min(traj["f_cmd_n"])) if len(t) else None,
            "thrust_max_n": float(np.max(traj["f_cmd_n"])) if len(t) else None,
            "wall_s": wall_s,
            "realtime_factor": (flown / wall_s) if wall_s else None,
            "links": ls,
            "link_loss_total": int(sum(lost)) if lost else 0,
            # realtime: samples a receiver never got because it had stopped first (not the network's loss)
            "link_in_flight_at_end_total": int(sum(x.get("in_flight_at_end") or 0 for x in ls)),
            "faults": {f"vehicle{i + 1}": r["faults"] for i, r in enumerate(reports) if r},
            "sim_faults": {f"sim{i + 1}": s["faults"] for i, s in enumerate(sims) if s},
            "complete": all(r is not None and not r.get("interrupted") and not r.get("error") for r in reports),
            "events": fleet_events(
                [e for r in reports if r for e in r.get("events", [])]
                + [
                    dict(e, vehicle=i)
                    for i, sim in enumerate(sims, start=1)
                    if sim
                    for e in sim.get("sensor_events", [])
                ],
                sc,
            ),
            "crashes": crashes(reports, sims) + collisions(traj, sc),
            "motor_failures": [after_failure(f, traj, sc.settle_band_m) for f in motor_failures(sims, reports)],
            "leader_timeout_s": sc.leader_timeout_s,
            "topology": sc.topology,
        }
    )
    m.update(fom.min_separation(traj))
    m["per_vehicle"] = fom.slot_errors(traj, sc.steady_window_s) if len(t) else []
    for row in m["per_vehicle"]:
        sel = traj["vehicle"] == row["vehicle"]
        row.update(
            {
                "max_tilt_deg": float(np.max(traj["tilt_deg"][sel])),
                "thrust_min_n": float(np.min(traj["f_cmd_n"][sel])),
                "thrust_max_n": float(np.max(traj["f_cmd_n"][sel])),
            }
        )
    est = fom.estimation(traj)
    if est:
        m["estimation_error_rms_m"] = est["estimation_error_rms_m"]
        m["estimation_error_max_m"] = est["estimation_error_max_m"]
        m["nees"] = est["nees"]
        for row in m["per_vehicle"]:
            row.update(next((e for e in est["per_vehicle"] if e["vehicle"] == row["vehicle"]), {}))
    m["sensors"] = sc.sensors.table()
    m["estimator"] = sc.estimator
    if realtime:
        m["tick_lateness_ms"] = {f"sim{i + 1}": s.get("tick_lateness_ms") for i, s in enumerate(sims) if s}
        m["realtime"] = realtime_health([s for s in sims if s])
    return m


def _in_flight_at_end(send_us: dict[int, int], recv_us: dict[int, int]) -> int:
    """Samples (by frame) sent after the last frame the receiver got (the stamps unpacked)."""
    last = max(recv_us, default=-1)
    return sum(1 for k in send_us if k > last)


def crashes(reports: list, sims: list) -> list[dict]:
    """The controllers' crash events, and a crash for each vehicle whose FDM diverged without
    one (its state left any physical range: the sim node held it there)."""
    out = [e for r in reports if r for e in r.get("events", []) if e["event"] == "crash"]
    named = {e["vehicle"] for e in out}
    for i, sim in enumerate(sims, start=1):
        t = (sim or {}).get("diverged_at_s")
        if t is not None and i not in named:
            out.append(
                {
                    "t_s": t,
                    "event": "crash",
                    "vehicle": i,
                    "why": "its FDM diverged (the state left any physical range)",
                }
            )
    return out


def collisions(traj: dict[str, np.ndarray], sc) -> list[dict]:
    """A crash for each two vehicles that touched (sil/metrics.py collisions)."""
    return fom.collisions(traj, {v: aircraft_model.load(sc.airframe(v)).size_m for v in range(1, sc.vehicles + 1)})


def motor_failures(sims: list, reports: list) -> list[dict]:
    """Each injected motor failure (from the sim nodes) with its detection by the vehicle
    (detected_s, after_s, reallocated), or detected_s None when it was never judged failed;
    and detections of rotors that did not fail (injected False), which should never be."""
    out = []
    for i, (sim, rep) in enumerate(zip(sims, reports, strict=True), start=1):
        found = [e for e in (rep or {}).get("events", []) if e["event"] == "motor_failure_detected"]
        for f in (sim or {}).get("motor_failures", []):
            d = next((e for e in found if e["rotor"] == f["rotor"]), None)
            if d is not None:
                found.remove(d)
            out.append(
                {
                    "vehicle": i,
                    "rotor": f["rotor"],
                    "t_s": f["t_s"],
                    "injected": True,
                    "detected_s": d["t_s"] if d else None,
                    "after_s": round(d["t_s"] - f["t_s"], 6) if d else None,
                    "reallocated": d["reallocated"] if d else None,
                }
            )
        out += [
            {
                "vehicle": i,
                "rotor": d["rotor"],
                "t_s": None,
                "injected": False,
                "detected_s": d["t_s"],
                "after_s": None,
                "reallocated": d["reallocated"],
            }
            for d in found
        ]
    return out


def after_failure(f: dict, traj: dict, band_m: float) -> dict:
    """The failed vehicle's flight from its failure on: largest slot error (m) and tilt (deg),
    lowest height (m), and when its slot error was last outside the settle band (s)."""
    if not f["injected"] or not len(traj["t_s"]):
        return f
    sel = (traj["vehicle"] == f["vehicle"]) & (traj["t_s"] >= f["t_s"] - 1e-9)
    if not sel.any():
        return f
    err, t = traj["slot_error_m"][sel], traj["t_s"][sel]
    out = np.nonzero(err > band_m)[0]
    return {
        **f,
        "max_slot_error_after_m": float(err.max()),
        "max_tilt_after_deg": float(traj["tilt_deg"][sel].max()),
        "min_height_after_m": float(traj["z_up_m"][sel].min()),
        "back_in_band_s": None
        if len(out) and out[-1] == len(t) - 1
        else round(float(t[out[-1] + 1] - f["t_s"]), 6)
        if len(out)
        else 0.0,
    }


REALTIME_MISSED_PCT_MAX = 0.1  # a realtime flight holds its rate when fewer ticks than this miss their slot ...
REALTIME_P99_MS_MAX = 5.0  # ... and 99 % of the ticks start less than this late


def realtime_health(sims: list[dict]) -> dict:
    """Whether the host held the control rate, from the sim nodes' tick reports: the share of
    ticks that started a whole period late (missed), the worst node's p99 lateness and the
    latest tick, and `ok` against REALTIME_MISSED_PCT_MAX and REALTIME_P99_MS_MAX."""
    ticks = sum(s.get("ticks") or 0 for s in sims)
    missed = sum(s.get("missed_deadlines") or 0 for s in sims)
    lat = [s["tick_lateness_ms"] for s in sims if s.get("tick_lateness_ms")]
    p99 = max((x["p99"] for x in lat), default=None)
    worst = max((x["max"] for x in lat), default=None)
    pct = 100.0 * missed / ticks if ticks else None
    ok = pct is not None and pct < REALTIME_MISSED_PCT_MAX and p99 is not None and p99 < REALTIME_P99_MS_MAX
    return {
        "missed_pct": pct,
        "p99_lateness_ms": p99,
        "max_lateness_ms": worst,
        "ok": ok,
        "ticks": ticks,
        "limits": {"missed_pct_max": REALTIME_MISSED_PCT_MAX, "p99_lateness_ms_max": REALTIME_P99_MS_MAX},
    }


def _realtime_text(rt: dict) -> str:
    if rt["missed_pct"] is None:
        return "no ticks reported"
    return (
        f"{rt['missed_pct']:.3f} % of ticks missed (< {rt['limits']['missed_pct_max']} %), p99 lateness "
        f"{rt['p99_lateness_ms']:.2f} ms (< {rt['limits']['p99_lateness_ms_max']} ms), max {rt['max_lateness_ms']:.1f} ms"
    )


def fleet_events(vehicle_events: list[dict], sc) -> list[dict]:
    """What the vehicles report (each event with its vehicle) and the scenario's [[events]],
    in time order, vehicle by vehicle within a period."""
    return sorted(vehicle_events + scenario_events(sc), key=lambda e: (e["t_s"], e.get("vehicle", 0)))


def scenario_events(sc) -> list[dict]:
    """The scenario's [[events]] as flown: each takes effect from the first control period at
    or after its time (the same period every run)."""
    out = []
    for e in sc.events:
        d = e.to_dict()
        if "vehicle" in d:  # whom it was for: a list, kept apart from a report's own vehicle number
            d["for_vehicles"] = d.pop("vehicle")
        out.append(
            {
                "t_s": e.at_s,
                "event": "+".join(e.kinds()),
                "period": math.ceil(e.at_s * sc.control_rate_hz - 1e-9),
                "transition_s": e.transition_s,
                **d,
            }
        )
    return out


def motor_text(f: dict) -> str:
    who = f"vehicle {f['vehicle']} rotor {f['rotor']}"
    if not f["injected"]:
        return f"{who} judged failed at {f['detected_s']:.2f} s but it did not fail"
    if f["detected_s"] is None:
        return f"{who} failed at {f['t_s']:.2f} s, never detected"
    text = f"{who} failed at {f['t_s']:.2f} s, detected {1e3 * f['after_s']:.0f} ms later, " + (
        "re-allocated" if f["reallocated"] else "could not re-allocate"
    )
    if "max_slot_error_after_m" in f:
        text += (
            f"; after it: slot error <= {f['max_slot_error_after_m']:.3f} m, tilt <= {f['max_tilt_after_deg']:.0f} deg"
        )
    return text


def check(m: dict, expect) -> list[tuple[str, str, bool]]:
    """(name, text, passed) for each threshold of the scenario's [expect] table."""
    rows = []
    if not m.get("flown_s"):
        return [("flight", "nothing was flown", False)]
    if expect.steady_error_max_m is not None:
        v = m["steady_error_m"]
        rows.append(
            (
                "steady error",
                f"{v:.4f} m (< {expect.steady_error_max_m} m)",
                v is not None and math.isfinite(v) and v < expect.steady_error_max_m,
            )
        )
    if expect.settle_time_max_s is not None:
        v = m["settle_time_s"]
        rows.append(
            (
                "settle time",
                ("never" if v is None else f"{v:.2f} s") + f" (< {expect.settle_time_max_s} s)",
                v is not None and v < expect.settle_time_max_s,
            )
        )
    if expect.link_loss_max is not None:
        v = m["link_loss_total"]
        rows.append(("link loss", f"{v} (<= {expect.link_loss_max})", v <= expect.link_loss_max))
    rt = m.get("realtime")
    if rt is not None:
        rows.append(("realtime", _realtime_text(rt), bool(rt["ok"])))
    crashes = m.get("crashes") or []
    rows.append(
        (
            "crashes",
            f"{len(crashes)} (<= {expect.crashes_max})"
            + "".join(f"; vehicle {c['vehicle']} at {c['t_s']:.2f} s: {c['why']}" for c in crashes[:3]),
            len(crashes) <= expect.crashes_max,
        )
    )
    mf = m.get("motor_failures") or []
    if mf:
        missed = [f for f in mf if f["injected"] and f["detected_s"] is None]
        false = [f for f in mf if not f["injected"]]
        text = "; ".join(motor_text(f) for f in mf[:4])
        rows.append(("motor failures", text, not missed and not false))
    if expect.min_separation_m is not None:
        v = m.get("min_separation_m")
        pair = m.get("min_separation_pair")
        where = "" if not pair else f" (vehicles {pair[0]} and {pair[1]} at t = {m['min_separation_t_s']:.2f} s)"
        rows.append(
            (
                "min separation",
                ("-" if v is None else f"{v:.2f} m") + where + f" (>= {expect.min_separation_m} m)",
                v is None or v >= expect.min_separation_m,
            )
        )
    for key, metric, what in (
        ("estimation_error_rms_max_m", "estimation_error_rms_m", "estimation error rms"),
        ("estimation_error_max_max_m", "estimation_error_max_m", "estimation error max"),
    ):
        limit = getattr(expect, key)
        if limit is not None:
            v = m.get(metric)
            rows.append(
                (
                    what,
                    ("no estimate (truth profile)" if v is None else f"{v:.4f} m") + f" (< {limit} m)",
                    v is not None and math.isfinite(v) and v < limit,
                )
            )
    if expect.nees_max is not None:
        v = (m.get("nees") or {}).get("mean")
        rows.append(
            (
                "mean NEES",
                ("no estimate (truth profile)" if v is None else f"{v:.2f}") + f" (< {expect.nees_max})",
                v is not None and math.isfinite(v) and v < expect.nees_max,
            )
        )
    if expect.max_tilt_deg is not None:
        v = m["max_tilt_deg"]
        rows.append(
            ("max tilt", f"{v:.1f} deg (<= {expect.max_tilt_deg} deg)", v is not None and v <= expect.max_tilt_deg)
        )
    return rows
