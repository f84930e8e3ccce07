"""flight.rrd: a run folder's flight as a Rerun recording, scrubbable in simulated time.

Written after the flight from the run folder's trajectory.csv, its scenario and its
metrics (so a run folder without one, an older one or one flown with --no-rrd, can be
converted the same way: `python -m analysis.view RUN`). The timeline is `sim_time`, the
flight's simulated seconds. Every per-period quantity goes in with Rerun's columnar API
(`send_columns`), one call per entity, not one log call per row.

The scene, ENU with Z up (metres):
- /world/vehicles/{i}: the vehicle's pose (Transform3D: its position, its attitude as a
  quaternion, body FLU into ENU); under it /body, its arms and rotors from the airframe;
- /world/trails/{i}: its track; /world/slots/{i}: its slot on the formation, and
  /world/slot_lines/{i} the line from the vehicle to it;
- /world/links: the topology's links (who hears whom), green when the link lost nothing,
  orange when it lost some, red when it lost more than 5 %;
- /world/leader_path: the leader's reference path; /world/estimates/{i}: with sensors,
  where the vehicle believed it was;
- /events: the flight's events (scenario events, commands, faults, crashes) as text at
  their times;
- /plots/...: each vehicle's slot error, tilt, thrust command and each rotor's thrust
  (kf x its throttle), I_a, with sensors the estimate's error, and each vehicle link's
  loss a second (/plots/link_loss/leader_to_vehicle2, ...: metrics.json's `loss_by_s`,
  where it has it).
rerun-sdk is the `view` extra (`pip install "formation-sil[view]"`); without it `write`
raises RecordingUnavailable saying so.
"""

from __future__ import annotations

import math
import shutil
import sys
import urllib.parse
from pathlib import Path
from typing import Any

import numpy as np

from aircraft import model as aircraft_model
from bridge import trajectory
from sil import runfolder

FILE = "flight.rrd"
INSTALL_HINT = 'pip install "formation-sil[view]" (rerun-sdk)'
TIMELINE = "sim_time"
UNAVAILABLE = f"no {FILE}: the view needs rerun-sdk: {INSTALL_HINT}"


class RecordingUnavailable(RuntimeError):
    """rerun-sdk is not installed; the message says how to get it."""


def _rerun():
    try:
        import rerun as rr
        import rerun.blueprint as rrb
    except ImportError:
        raise RecordingUnavailable(UNAVAILABLE) from None
    return rr, rrb


def web_url(web_port: int, grpc_port: int) -> str:
    """The address that opens what a loopback gRPC server serves in the web viewer."""
    proxy = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    return f"http://127.0.0.1:{web_port}/?url={urllib.parse.quote(proxy, safe='')}"


def rerun_cli() -> list[str]:
    """Rerun's command line (the viewer and its servers), as installed with rerun-sdk."""
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun"]


def quaternions_xyzw(roll_deg: np.ndarray, pitch_deg: np.ndarray, heading_deg: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (x, y, z, w) of the attitude body FLU into ENU, from aviation
    Euler angles (deg; heading clockwise from north): the NED/FRD quaternion of the
    angles, between the fixed turns NED -> ENU and FLU -> FRD (bridge/frames.py's
    attitude_ned_to_enu), vectorised."""
    r, p, h = (np.radians(np.asarray(a, dtype=float)) / 2.0 for a in (roll_deg, pitch_deg, heading_deg))
    cr, sr, cp, sp, ch, sh = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(h), np.sin(h)
    ned = np.stack(  # (w, x, y, z) of R = Rz(heading) Ry(pitch) Rx(roll), FRD into NED
        [
            cr * cp * ch + sr * sp * sh,
            sr * cp * ch - cr * sp * sh,
            cr * sp * ch + sr * cp * sh,
            cr * cp * sh - sr * sp * ch,
        ],
        axis=1,
    )
    k = math.sqrt(0.5)
    q = _mul(np.array([0.0, k, k, 0.0]), ned)  # NED -> ENU: half a turn about (1, 1, 0)
    q = _mul(q, np.array([0.0, 1.0, 0.0, 0.0]))  # FLU -> FRD: half a turn about x
    return np.column_stack([q[:, 1], q[:, 2], q[:, 3], q[:, 0]])


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products of (w, x, y, z) quaternions, row by row (either may be one)."""
    aw, ax, ay, az = np.moveaxis(np.atleast_2d(a), 1, 0)
    bw, bx, by, bz = np.moveaxis(np.atleast_2d(b), 1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=1,
    )


def _link_colour(link: dict) -> tuple[int, int, int]:
    sent, lost = link.get("sent") or 0, (link.get("lost") or 0) + (link.get("injected_loss") or 0)
    if not lost:
        return (60, 200, 90)
    return (230, 60, 50) if sent and lost / sent > 0.05 else (240, 160, 40)


def write(run: Path, sc, metrics: dict | None = None, traj: dict[str, np.ndarray] | None = None) -> Path:
    """RUN/flight.rrd from the run folder's trajectory.csv (or `traj`, its columns), the
    scenario `sc` (controllers.scenario.Scenario) and metrics.json's dict; its path."""
    rr, rrb = _rerun()
    run = Path(run)
    traj = traj if traj is not None else trajectory.read(run / "trajectory.csv")
    metrics = metrics or {}
    path = run / FILE
    rec = rr.RecordingStream("formation_sil", recording_id=f"{sc.name}-{sc.seed}")
    rec.save(str(path))
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    formation = sc.formation_model
    times = np.unique(traj["t_s"])
    vehicles = np.unique(traj["vehicle"]).astype(int)
    leaders = {float(t): formation.leader(float(t)) for t in times}  # every vehicle's slot of a period shares it
    if len(times):
        lead = np.array([leaders[float(t)].r for t in times])
        rec.log("/world/leader_path", rr.LineStrips3D([lead], colors=[(150, 150, 150)], radii=0.01), static=True)
    positions: dict[int, np.ndarray] = {}
    for v in vehicles:
        sel = traj["vehicle"] == v
        t = traj["t_s"][sel]
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        pos = np.column_stack([traj["x_east_m"][sel], traj["y_north_m"][sel], traj["z_up_m"][sel]])
        positions[int(v)] = pos
        quat = quaternions_xyzw(traj["roll_deg"][sel], traj["pitch_deg"][sel], traj["heading_deg"][sel])
        rec.send_columns(
            f"/world/vehicles/{v}", indexes=idx, columns=rr.Transform3D.columns(translation=pos, quaternion=quat)
        )
        model = aircraft_model.load(sc.airframe(int(v)))
        _body(rr, rec, int(v), model)
        rec.log(f"/world/trails/{v}", rr.LineStrips3D([pos], radii=0.005), static=True)
        slot = np.array([formation.desired(int(v), float(x), leaders[float(x)]) for x in t])
        rec.send_columns(f"/world/slots/{v}", indexes=idx, columns=rr.Points3D.columns(positions=slot))
        lines = np.stack([pos, slot], axis=1)  # (N, 2, 3): one strip of two points a period
        rec.send_columns(
            f"/world/slot_lines/{v}",
            indexes=idx,
            columns=rr.LineStrips3D.columns(strips=lines).partition([1] * len(t)),
        )
        scalars: dict[str, np.ndarray] = {
            "slot_error_m": traj["slot_error_m"][sel],
            "tilt_deg": traj["tilt_deg"][sel],
            "thrust_n": traj["f_cmd_n"][sel],
        }
        if "xe_east_m" in traj and np.any(np.isfinite(traj["xe_east_m"][sel])):
            est = np.column_stack([traj["xe_east_m"][sel], traj["ye_north_m"][sel], traj["ze_up_m"][sel]])
            rec.send_columns(f"/world/estimates/{v}", indexes=idx, columns=rr.Points3D.columns(positions=est))
            scalars["estimation_error_m"] = np.linalg.norm(est - pos, axis=1)
        for name, values in scalars.items():
            rec.send_columns(f"/plots/{name}/{v}", indexes=idx, columns=rr.Scalars.columns(scalars=values))
        throttles = np.column_stack([traj[f"T{n}"][sel] for n in range(1, len(model.rotors) + 1)])
        rec.send_columns(  # one series a rotor: thrust = kf x throttle (the model's Eq. 13)
            f"/plots/rotor_thrust_n/{v}", indexes=idx, columns=rr.Scalars.columns(scalars=model.kf_n * throttles)
        )
    _links(rr, rec, sc, traj, positions, metrics)
    _link_loss(rr, rec, metrics, sc)
    t_ia, ia = trajectory.formation_error(traj)
    if len(t_ia):
        rec.send_columns(
            "/plots/I_a_m", indexes=[rr.TimeColumn(TIMELINE, duration=t_ia)], columns=rr.Scalars.columns(scalars=ia)
        )
    _events(rr, rec, metrics.get("events") or [])
    rec.send_blueprint(
        rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="/world", name="formation"),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin="/plots/slot_error_m", name="slot error, m"),
                    rrb.TimeSeriesView(origin="/plots/I_a_m", name="I_a, m"),
                    rrb.TimeSeriesView(origin="/plots/link_loss", name="link loss, share of each second's samples"),
                    rrb.TextLogView(origin="/events", name="events"),
                ),
                column_shares=[3, 2],
            )
        )
    )
    rec.disconnect()  # writes the file's footer
    return path


def _body(rr: Any, rec: Any, v: int, model: aircraft_model.VehicleModel) -> None:
    """The airframe in body axes: an arm from the centre to each rotor, the rotors, the axes."""
    rotors = np.array([r.position_m for r in model.rotors])
    arms = [[(0.0, 0.0, 0.0), tuple(p)] for p in rotors]
    rec.log(f"/world/vehicles/{v}/body/arms", rr.LineStrips3D(arms, radii=0.01, colors=[(40, 40, 40)]), static=True)
    rec.log(
        f"/world/vehicles/{v}/body/rotors",
        rr.Points3D(rotors, radii=model.prop_radius_m, colors=[(90, 140, 230)]),
        static=True,
    )
    a = model.arm_length_m
    rec.log(
        f"/world/vehicles/{v}/body/axes",
        rr.Arrows3D(vectors=[(a, 0, 0), (0, a, 0), (0, 0, a)], colors=[(230, 60, 50), (60, 200, 90), (60, 90, 230)]),
        static=True,
    )


def _links(rr: Any, rec: Any, sc, traj, positions: dict[int, np.ndarray], metrics: dict) -> None:
    """The topology's links, one strip per link a period, coloured by the link's health."""
    pairs = [(a, b) for a in range(1, sc.vehicles + 1) for b in sc.heard_by(a) if a in positions and b in positions]
    if not pairs:
        return
    health = {x["link"]: x for x in metrics.get("links", []) if "->" in x.get("link", "")}
    colours = []
    for a, b in pairs:
        colours.append(_link_colour(health.get(runfolder.link_name(a, b), {})))
    n = min(len(p) for p in positions.values())
    t = traj["t_s"][traj["vehicle"] == 1][:n] if 1 in positions else np.unique(traj["t_s"])[:n]
    strips = np.empty((n, len(pairs), 2, 3))
    for k, (a, b) in enumerate(pairs):
        strips[:, k, 0] = positions[a][:n]
        strips[:, k, 1] = positions[b][:n]
    rec.send_columns(
        "/world/links",
        indexes=[rr.TimeColumn(TIMELINE, duration=t)],
        columns=rr.LineStrips3D.columns(strips=strips.reshape(-1, 2, 3)).partition([len(pairs)] * n),
    )
    rec.log("/world/links", rr.LineStrips3D.from_fields(colors=colours, radii=0.008), static=True)


def link_loss(metrics: dict, rate_hz: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each vehicle link's loss over time from metrics.json's `links` (their `loss_by_s`,
    sil/runfolder.py): link name -> (t in s at the end of each second, the share of that
    second's samples that never reached the receiving vehicle's step). Links without it (a
    sim link, an older run folder) are left out."""
    out = {}
    for link in metrics.get("links", []):
        share = link.get("loss_by_s")
        if share:
            t = np.arange(1, len(share) + 1) * (round(rate_hz) / rate_hz)
            out[link["link"]] = (t, np.asarray(share, dtype=float))
    return out


def entity_of_link(name: str) -> str:
    """A link's name as an entity path part ("leader->vehicle2" -> "leader_to_vehicle2":
    Rerun escapes '>' in a path)."""
    return name.replace("->", "_to_")


def _link_loss(rr: Any, rec: Any, metrics: dict, sc) -> None:
    for name, (t, share) in link_loss(metrics, sc.control_rate_hz).items():
        rec.send_columns(
            f"/plots/link_loss/{entity_of_link(name)}",
            indexes=[rr.TimeColumn(TIMELINE, duration=t)],
            columns=rr.Scalars.columns(scalars=share),
        )


def _events(rr: Any, rec: Any, events: list[dict]) -> None:
    if not events:
        return
    by_time: dict[float, list[str]] = {}  # the events of one time in one line: a timeline row each
    for e in events:
        by_time.setdefault(float(e["t_s"]), []).append(_event_text(e))
    t = np.array(sorted(by_time))
    text = [" | ".join(by_time[x]) for x in sorted(by_time)]
    rec.send_columns("/events", indexes=[rr.TimeColumn(TIMELINE, duration=t)], columns=rr.TextLog.columns(text=text))


def _event_text(e: dict) -> str:
    who = f"V{e['vehicle']} " if "vehicle" in e else ""
    rest = ", ".join(
        f"{k} {v}" for k, v in e.items() if k not in ("t_s", "event", "vehicle") and not isinstance(v, dict)
    )
    return f"{who}{e['event']}" + (f": {rest}" if rest else "")
