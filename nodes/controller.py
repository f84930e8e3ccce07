"""The controller node: one vehicle's laws in the loop, as the paper's Simulink.

    python -m nodes.node --vehicle 2 --sim 127.0.0.1:49001 --scenario RUN/scenario.toml --out RUN

It subscribes to its sim node's state (X-Plane DSEL), runs the per-vehicle step
(controllers/step.py) at the control rate and sends the airframe's throttles back as DATA
record 25. It is MAVLink system `vehicle`: the leader (1) sends LOCAL_POSITION_NED to every
follower each control period (nodes/vehicle_links.py); a follower computes Eq. 30
from it. Telemetry goes to a ground station (nodes/gcs_port.py) and to the node's tlog.

The pieces: the flight loops are nodes/loops.py, start-up (command line, the
launcher's READY/GO handshake, signals, the report file) is nodes/node.py. Rows
(vehicle<N>.rows, binary), tlog records and estimates are buffered and written every
FLUSH_EVERY periods (at the end of a lockstep batch) and when the node closes, however the
flight ends short of SIGKILL (an exception, SIGINT, SIGTERM): an interrupted flight leaves
them complete up to that moment. A write of each log every FLUSH_EVERY periods, not one a
period: a period's row alone cost a system call.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from bridge import frames, lanes, mavlink_io, stamps, trajectory, xplane
from bridge.faults import LinkFaults
from bridge.tlog import TlogWriter
from controllers import scenario as scenario_mod
from controllers.law import VehicleState
from controllers.sensors import Readings
from controllers.step import VehicleStep
from nodes import sensorwire
from nodes.gcs import GroundStationLink, vehicle_type
from nodes.gcs_port import GcsPort
from nodes.signing import Verifier, sign_outgoing
from nodes.simlink import SimLink
from nodes.vehicle_links import VehicleIn, VehicleOut

_tuple_new = tuple.__new__  # a NamedTuple from its fields' tuple, without its Python-level __new__
STATUS_EVERY = 45  # control frames between STATUS lines
FLUSH_EVERY = lanes.BATCH  # control frames between writes of the logs (0.71 s at 90 Hz)
LOG_BUFFER_BYTES = 1 << 16  # each log file's buffer: FLUSH_EVERY periods of rows or tlog records fit


def link_id(sender: int, receiver: int) -> int:
    """The fault layer's id of a vehicle link (the leader's links keep the star's ids, so a
    faulty star flight meets the same fates as before topologies)."""
    return 100 + receiver if sender == 1 else 10000 * sender + receiver


class ControllerNode:
    def __init__(
        self,
        vehicle: int,
        sc: scenario_mod.Scenario,
        *,
        xp_sock,
        mav_sock,
        sim_addr,
        followers=(),
        gcs_sock=None,
        gcs_addr=None,
        api_sock=None,
        api_addr=None,
        view_sock=None,
        view_addr=None,
        out_dir: Path | None = None,
        lockstep: bool = True,
        epoch_us: int = 0,
        status=None,
        model=None,
        sign_key: bytes | None = None,
        tlog: bool = True,
    ):
        """`tlog` False: no vehicle<N>.tlog, and no telemetry made when no ground station or
        API port would receive it either (a sweep's flight, whose run folder is not kept)."""
        self.step = VehicleStep(vehicle, sc, model)
        self.i, self.sc, self.model = vehicle, sc, self.step.model
        self.rate = sc.control_rate_hz
        self.sim = tuple(sim_addr)
        self.lockstep, self.epoch_us = lockstep, epoch_us
        self.status = status or (lambda d: None)
        self.faults: Counter = Counter()
        self.mav = mavlink_io.encoder(vehicle)
        self.verifier = None
        if sign_key is not None:
            sign_outgoing(self.mav, sign_key)
            self.verifier = Verifier(sign_key)
        period = 1.0 / self.rate
        self.simlink = SimLink(
            xp_sock,
            sim_addr,
            self.rate,
            who=f"vehicle {vehicle}",
            faults=self.faults,
            link_faults=LinkFaults(sc.sim_link, sc.seed, 300 + vehicle, period),
        )
        self._rows = self._tlog = None
        # trajectory.pack_raw's record, its packer looked up once: the row is written every period
        self._pack_row = trajectory.raw_struct(len(self.model.rotors)).pack
        if out_dir is not None:
            self._rows = open(Path(out_dir) / f"vehicle{vehicle}.rows", "wb", buffering=LOG_BUFFER_BYTES)
            self._tlog = TlogWriter(Path(out_dir) / f"vehicle{vehicle}.tlog", LOG_BUFFER_BYTES) if tlog else None
        link = GroundStationLink(
            self.mav, self.step, sc.tangent_frame(), self.rate, mav_type=vehicle_type(len(self.model.rotors))
        )
        self.gcs = GcsPort(
            [(gcs_sock, gcs_addr), (api_sock, api_addr), (view_sock, view_addr)],
            link,
            self.faults,
            self.log_packets,
            self.verifier,
            recording=self._tlog is not None,
        )
        # Both ends of the vehicle links: the topology says who hears whom (`followers` are
        # the addresses of the vehicles that hear this one).
        self.out = VehicleOut(mav_sock, self.mav, followers, self.faults, self.log_packets)
        self.inp = VehicleIn(
            mav_sock,
            vehicle,
            self.rate,
            self.faults,
            {
                j: LinkFaults(sc.link_faults(j, vehicle), sc.seed, link_id(j, vehicle), period)
                for j in sc.hears(vehicle)
            },
            self.step.hear,
            lockstep=lockstep,
            follows=sc.followed(vehicle),
            verifier=self.verifier,
        )
        mav_sock.settimeout(None)  # blocking; timeouts are the kernel's (netio.set_recv_timeout)
        self.frames = 0
        self.answered_t = -1.0  # realtime: the sim time of the newest state answered, s
        self.poll_at = 0  # realtime: the frame from which the ground-station sockets are read again
        self.cpu0: float | None = None  # process CPU time when the flight started
        self.lane: lanes.Member | None = None
        self.busy_since: float | None = None  # perf_counter at the start of the period being controlled
        self.busy_t = 0.0  # that period's flight time, s
        # where the time goes (s, summed): the leader link, the control law, logging, waiting in the lane
        self.timing = {"leader_link": 0.0, "control": 0.0, "log": 0.0, "lane_wait": 0.0}
        # with sensors: what the vehicle knows (its estimate) is what it tells; the truth is logged
        self.sensing = self.step.estimator is not None
        self._g0 = self.model.world.g0_m_s2
        self._tangent = sc.tangent_frame()
        self._known_k = -1
        self._told: xplane.SimState | None = None
        self.readings: Readings | None = None
        self._est = None
        if self.sensing and out_dir is not None:
            self._est = open(Path(out_dir) / f"vehicle{vehicle}.est", "wb", buffering=LOG_BUFFER_BYTES)

    def log_packets(self, t: float, packets: bytes | list[bytes]) -> None:
        """Log one packet, or several with the same stamp in one write."""
        if self._tlog is not None:
            t_us = self.epoch_us + int(round(t * 1e6)) if self.lockstep else int(time.time() * 1e6)
            self._tlog.write(t_us, packets)

    # --- one control period ----------------------------------------------------------------
    def told(self, k: int, s: xplane.SimState) -> xplane.SimState:
        """What the vehicle tells of itself at frame k: the sim's state s without sensors; with
        them, its estimate from that period's readings (made once a frame, before the law)."""
        if not self.sensing:
            return s
        if self._known_k != k:
            t = s.t if not self.lockstep else k / self.rate
            self.readings = sensorwire.readings(t, s.sensors, self._g0)
            e = self.step.know(t, VehicleState(t, s.r, s.v, s.R, s.w), self.readings)
            euler = frames.matrix_ned_to_euler(frames.attitude_enu_to_ned(e.R))
            geo = self._tangent.to_geodetic(e.r)
            self._told = xplane.SimState(t, e.r, e.v, euler, e.w, geo, s.throttles)
            self._known_k = k
        assert self._told is not None
        return self._told

    def control(self, k: int, s: xplane.SimState):
        """The per-vehicle step for frame k: (output, command r_d, time t)."""
        t0 = time.perf_counter()
        t = s.t if not self.lockstep else k / self.rate
        self.inp.own_t = t
        self.busy_t, self.busy_since = t, t0  # a StallWatch names a period that does not return
        if self.sensing:
            self.told(k, s)  # the estimate first: the step reads it
        res = self.step.update(t, _tuple_new(VehicleState, (t, s.r, s.v, s.R, s.w)), self.readings)
        self.busy_since = None
        if res.event:
            self._announce(t, res.event)
        self.timing["control"] += time.perf_counter() - t0
        return res.output, res.ref.r, t

    def _announce(self, t: float, event: str) -> None:
        tracker = self.step.tracker
        age = tracker.age(t) if tracker is not None else 0.0
        if event == "leader_lost":
            text = f"V{self.i} leader lost {age:.2f}s: holding slot"
            severity = mavlink_io.mavlink2.MAV_SEVERITY_WARNING
        else:
            text = f"V{self.i} leader back: rejoining"
            severity = mavlink_io.mavlink2.MAV_SEVERITY_INFO
        print(f"[ctrl{self.i}] t = {t:.3f} s: {text}", file=sys.stderr, flush=True)
        self.gcs.statustext(t, severity, text)

    def log(self, k: int, s: xplane.SimState, out, r_d, t: float) -> None:
        """Raw row, telemetry and status for frame k: done while the sim steps the next frame.
        Derived columns (degrees, tilt, slot error) are computed after the flight."""
        t0 = time.perf_counter()
        if self._rows is not None:
            self._rows.write(self._pack_row(t, self.i, *s.r, *s.v, *s.euler_ned, *s.w, *out.throttles, out.f, *r_d))
        if self.sensing:
            self._log_estimate(t, s)
            self.gcs.link.sensed(self.readings, self.step.estimate)
            self.gcs.telemetry(k, self.told(k, s), t)
        else:
            self.gcs.telemetry(k, s, t)
        if k % STATUS_EVERY == 0:
            err = math.dist(self.step.formation.desired(self.i, t), s.r)
            self.status({"vehicle": self.i, "frame": k, "t": t, "slot_error_m": err})
        if k % FLUSH_EVERY == FLUSH_EVERY - 1:
            self.flush()
        self.frames = k + 1
        self.timing["log"] += time.perf_counter() - t0

    def _log_estimate(self, t: float, s: xplane.SimState) -> None:
        """The estimate's position and its NEES against the truth (vehicle<N>.est)."""
        est = self.step.estimate
        if self._est is None or est is None:
            return
        e = [est.state.r[j] - s.r[j] for j in range(3)]
        self._est.write(trajectory.pack_est(t, est.state.r, frames.nees3(e, est.pos_cov)))

    # --- the end ---------------------------------------------------------------------------
    def report(self, interrupted: bool = False, error: str | None = None) -> dict:
        sim, out = self.simlink.stats, self.out.stats
        links: dict[str, Any] = {
            "sim": dict(sim, send_us=stamps.pack(sim["send_us"]), recv_us=stamps.pack(sim["recv_us"])),
            "vehicle_out": dict(out, send_us=stamps.pack(out["send_us"])),
            "vehicle_in": {
                str(j): dict(
                    st,
                    recv_us=stamps.pack(st["recv_us"]),
                    delivered_frames=sorted(st["delivered_frames"]),
                    injected_loss=self.inp.link_faults[j].lost,
                )
                for j, st in self.inp.stats.items()
            },
            "gcs": self.gcs.stats,
            "undelivered_at_end": self.inp.undelivered,
        }
        links["sim"]["injected_loss"] = self.simlink.link_faults.lost if self.simlink.link_faults else 0
        if self.verifier is not None:
            self.faults.update({f"signing_{k}": v for k, v in self.verifier.rejected.items()})
        return {
            "vehicle": self.i,
            "airframe": self.model.name,
            "law": self.sc.law,
            "frames": self.frames,
            "faults": dict(self.faults),
            "links": links,
            "events": [dict(e, vehicle=self.i) for e in self.step.events],
            "sensors": self.step.sensors.profile,
            "estimator": self.sc.estimator if self.sensing else "truth",
            "gcs_requests": self.gcs.link.requests,
            "gcs_refused": self.gcs.link.refused,
            "interrupted": interrupted,
            "error": error,
            "cpu_s": None if self.cpu0 is None else time.process_time() - self.cpu0,
            "compiled_steps": self.step.cascade.compiled_steps,
            "timing_s": dict(self.timing, **{f"sim_{k}": v for k, v in self.simlink.timing.items()}),
            "lane": None if self.lane is None else {"batch": self.lane.batch, "cpus": lanes.usable_cpus()},
        }

    def flush(self) -> None:
        """What the logs hold in memory (rows, tlog records, estimates) to their files."""
        for fh in (self._rows, self._tlog, self._est):
            if fh is not None:
                fh.flush()

    def close(self) -> None:
        if self._rows is not None:
            self._rows.close()
        if self._tlog is not None:
            self._tlog.close()
        if self._est is not None:
            self._est.close()
