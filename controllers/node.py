"""The controller node: one vehicle's laws in the loop, as the paper's Simulink.

    python -m controllers.node --vehicle 2 --sim 127.0.0.1:49001 --scenario RUN/scenario.toml --out RUN

It subscribes to its sim node's state (X-Plane DSEL), runs the laws at the control rate and
sends the 8 throttles back as DATA record 25. It is MAVLink system `vehicle`: the leader
(1) sends LOCAL_POSITION_NED to every follower each control period (in a lockstep
fleet's lanes, a batch's samples together in one datagram: bridge/lanes.py); a follower
computes Eq. 30 from it. Telemetry goes to a ground station (and to the node's tlog).

Started by the launcher it prints `READY host mavlink-port xplane-port`, reads one `GO
{json}` line on stdin with its peers (its sim node; for the leader, the followers), prints `STATUS {json}` lines while it flies and
`DONE` at the end. Rows (vehicle<N>.rows, binary) and tlog records are written as they
are made, so an interrupted flight leaves them complete up to that moment.
"""

from __future__ import annotations

import argparse
import heapq
import itertools
import json
import math
import signal
import socket
import sys
import time
from collections import Counter
from pathlib import Path

from aircraft import model as aircraft_model
from bridge import lanes, netio, runtime, scenario as scenario_mod, trajectory, xplane
from bridge.faults import LinkFaults
from bridge.simlink import GIVE_UP_S, RETRY_S, LinkTimeout, SimLink
from bridge.tlog import TlogWriter
from controllers import formation, mavlink_io
from controllers.cascade import Command, VehicleController, VehicleState
from controllers.gcs import GroundStationLink
from controllers.leader_link import LeaderTracker
from controllers.signing import SigningError, Verifier, load_key, sign_outgoing
from controllers.position import LAWS

STATUS_EVERY = 45  # control frames between STATUS lines
END_GRACE_S = 0.1  # realtime: how long a follower listens for the leader's last sample
MAX_LEAD_S = 1.0  # realtime: a leader sample this far ahead of our own clock is not believed


class Stop(Exception):
    """SIGTERM or SIGINT."""


def _raise_stop(signum, frame):
    raise Stop()


class ControllerNode:
    def __init__(self, vehicle: int, sc: scenario_mod.Scenario, *, xp_sock, mav_sock, sim_addr,
                 followers=(), gcs_sock=None, gcs_addr=None, out_dir: Path | None = None,
                 lockstep: bool = True, epoch_us: int = 0, status=None, model=None, sign_key: bytes | None = None):
        if vehicle < 1:
            raise ValueError(f"vehicle numbers start at 1, got {vehicle}")
        self.i = vehicle
        self.sc = sc
        self.model = model or aircraft_model.load()
        self.ctrl = VehicleController(self.model, sc.law, sc.control_rate_hz)
        self.rate = sc.control_rate_hz
        self.mavsock, self.sim = mav_sock, tuple(sim_addr)
        self.followers = [tuple(f) for f in followers]
        self.gcs_sock, self.gcs_addr = gcs_sock, gcs_addr
        self.lockstep = lockstep
        self.epoch_us = epoch_us
        self.status = status or (lambda d: None)
        self.mav = mavlink_io.encoder(vehicle)
        self.leader_parser = mavlink_io.parser()
        self.gcs_parser = mavlink_io.parser()
        self.verifier = None
        if sign_key is not None:
            sign_outgoing(self.mav, sign_key)
            self.verifier = Verifier(sign_key)
        g = self.ctrl.gains
        lim = self.ctrl.limits
        att = self.model.spec["attitude"]
        self.gcs = GroundStationLink(self.mav, {
            "FORM_VEHICLE": vehicle, "FORM_LAW": LAWS.index(sc.law),
            "POS_K1": g.k1, "POS_K2": g.k2, "POS_K3": g.k3, "POS_K4": g.k4, "POS_KI": g.ki,
            "LIM_F_MIN_N": lim.f_min_n, "LIM_F_MAX_N": lim.f_max_n, "LIM_PHI_MAX_DEG": math.degrees(lim.phi_max_rad),
            "ATT_WN": att["natural_frequency_rad_s"], "ATT_ZETA": att["damping"],
            "ATT_YAW_WN": att["yaw_natural_frequency_rad_s"], "CTRL_RATE_HZ": sc.control_rate_hz,
        }, sc.control_rate_hz)
        self.faults: Counter = Counter()
        period = 1.0 / self.rate
        self.simlink = SimLink(xp_sock, sim_addr, self.rate, who=f"vehicle {vehicle}", faults=self.faults,
                               link_faults=LinkFaults(sc.sim_link, sc.seed, 300 + vehicle, period))
        self.tracker = LeaderTracker(sc.leader_timeout_s)
        self.leader_faults = LinkFaults(sc.leader_link, sc.seed, 100 + vehicle, period)
        self._leader_faulty = sc.leader_link.active
        self._fated = -1  # lockstep: leader frames whose fate is decided
        self._schedule: list = []  # (delivery frame or time, tie, frame, sample)
        self._tie = itertools.count()
        self._hold = None  # the last formation command, held while the leader is lost
        self.links = {
            "sim": self.simlink.stats,
            "leader_out": {"sent": 0, "peers": len(self.followers), "send_times": {}},
            "leader_in": {"received": 0, "delivered": 0, "recv_times": {}},
            "gcs": {"sent": 0, "received": 0},
        }
        self._rows = self._tlog = None
        if out_dir is not None:
            self._rows = open(Path(out_dir) / f"vehicle{vehicle}.rows", "wb", buffering=0)
            self._tlog = TlogWriter(Path(out_dir) / f"vehicle{vehicle}.tlog")
        self._leader_buf: dict[int, mavlink_io.LeaderSample] = {}
        self._unsent: list[tuple[int, bytes]] = []  # leader: (frame, LOCAL_POSITION_NED) not yet sent
        self._leader_bufsize = 4096  # bytes: a datagram of the leader link, at most
        self._own_t = 0.0
        mav_sock.settimeout(None)  # blocking; timeouts are the kernel's (netio.set_recv_timeout)
        self._mav_rcvtimeo: float | None = None
        self.frames = 0
        self._cpu0: float | None = None  # process CPU time when the flight started
        self._lane: lanes.Member | None = None
        # where the time goes (s, summed): the leader link, the control law, logging, waiting in the lane
        self.timing = {"leader_link": 0.0, "control": 0.0, "log": 0.0, "lane_wait": 0.0}

    # --- links -----------------------------------------------------------------------------
    def _tlog_write(self, t: float, packets: bytes | list[bytes]) -> None:
        """Log one packet, or several with the same stamp in one write."""
        if self._tlog is not None:
            t_us = self.epoch_us + int(round(t * 1e6)) if self.lockstep else int(time.time() * 1e6)
            self._tlog.write(t_us, packets)

    def _fault(self, kind: str) -> None:
        self.faults[kind] += 1

    def _recv_leader(self, timeout: float | None) -> bool:
        """Read one datagram of the leader link: wait up to `timeout` s (0: do not wait).
        False when none came. The kernel's own receive timeout on a blocking socket keeps
        it to one syscall per datagram."""
        if timeout:
            if timeout != self._mav_rcvtimeo:
                netio.set_recv_timeout(self.mavsock, timeout)
                self._mav_rcvtimeo = timeout
            flags = 0
        else:
            flags = socket.MSG_DONTWAIT
        try:
            buf, ancdata, _, addr = self.mavsock.recvmsg(self._leader_bufsize, netio.TIMESTAMP_CMSG_SPACE, flags)
        except (BlockingIOError, socket.timeout):
            return False
        self._on_leader_datagram(buf, addr, netio.kernel_rx_time(ancdata))
        return True

    def _drain_leader(self, timeout: float | None) -> None:
        """Read the leader link: wait up to `timeout` for the first datagram, then take what is queued."""
        if self._recv_leader(timeout):
            while self._recv_leader(0.0):
                pass

    def _on_leader_datagram(self, buf: bytes, addr, rx_time: float) -> None:
        """A datagram on the leader link, as it physically arrived (before the fault layer)."""
        if self.verifier is None:
            samples = mavlink_io.fast_local_positions(buf)
            if samples is not None:
                for sample in samples:
                    if sample.system_id != 1:
                        self._fault("not_the_leader")
                    else:
                        self._on_leader_sample(sample, rx_time)
                return
        for msg in self._parse(self.leader_parser, buf):
            kind = msg.get_type()
            if kind != "LOCAL_POSITION_NED":
                self._fault("leader_link_other_message")
                continue
            if msg.get_srcSystem() != 1:
                self._fault("not_the_leader")
                continue
            self._on_leader_sample(mavlink_io.decode_local_position(msg), rx_time)

    def _on_leader_sample(self, sample: mavlink_io.LeaderSample, rx_time: float) -> None:
        frame = mavlink_io.frame_of(sample.time_boot_ms, self.rate)
        link = self.links["leader_in"]
        if frame in link["recv_times"]:
            self._fault("leader_duplicate_datagram")
            return
        link["received"] += 1
        link["recv_times"][frame] = rx_time
        if self.lockstep:
            self._leader_buf[frame] = sample
        elif sample.t_s > self._own_t + MAX_LEAD_S:
            self._fault("leader_sample_future")
        else:
            now = time.monotonic()
            for delay in self.leader_faults.fate(frame, sample.t_s):
                heapq.heappush(self._schedule, (now + delay, next(self._tie), frame, sample))

    def _parse(self, parser, buf: bytes) -> list:
        """Valid (and, with a key, correctly signed and fresh) messages of one datagram."""
        try:
            msgs = mavlink_io.parse_datagram(parser, buf)
        except Exception:  # pymavlink raises its own MAVError on some garbage
            self._fault("mavlink_garbage")
            return []
        out = []
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self._fault("mavlink_bad_data")
            elif self.verifier is not None and not self.verifier.check(msg):
                self._fault("mavlink_rejected_signing")
            else:
                out.append(msg)
        return out

    def _deliver(self, sample: mavlink_io.LeaderSample) -> None:
        self.links["leader_in"]["delivered"] += 1
        if not self.tracker.offer(sample):
            self._fault("leader_sample_old")

    def _leader_lockstep(self, k: int) -> None:
        """Lockstep: deliver every leader sample the fault layer lets through by frame k.

        Fates depend on (seed, frame) only, so which samples count is known before they
        arrive; only those are waited for.
        """
        if not self._leader_faulty:  # every sample arrives, at its own frame
            self._fated = k
            self._deliver(self._wait_leader_frame(k))
        while self._fated < k:
            self._fated += 1
            j = self._fated
            for delay in self.leader_faults.fate(j, j / self.rate):
                due = self.leader_faults.delivery_frame(j, delay)
                heapq.heappush(self._schedule, (due, next(self._tie), j, None))
        while self._schedule and self._schedule[0][0] <= k:
            _, _, j, _ = heapq.heappop(self._schedule)
            self._deliver(self._wait_leader_frame(j))
        if k % 90 == 0:  # prune once a second, not every frame
            for old in [f for f in self._leader_buf if f < k - 100]:
                del self._leader_buf[old]

    def _wait_leader_frame(self, j: int) -> mavlink_io.LeaderSample:
        if j in self._leader_buf:
            return self._leader_buf[j]
        deadline = time.monotonic() + GIVE_UP_S
        while j not in self._leader_buf:
            self._recv_leader(RETRY_S)  # one datagram at a time: no empty read after the one we need
            if j not in self._leader_buf and time.monotonic() > deadline:
                raise LinkTimeout(f"vehicle {self.i}: no LOCAL_POSITION_NED of frame {j} from the leader "
                                  f"in {GIVE_UP_S:.0f} s")
        return self._leader_buf[j]

    def _leader_realtime(self) -> None:
        self._drain_leader(0.0)
        now = time.monotonic()
        while self._schedule and self._schedule[0][0] <= now:
            _, _, _, sample = heapq.heappop(self._schedule)
            self._deliver(sample)

    def _leader_position(self, k: int, s: xplane.SimState) -> None:
        """Frame k's LOCAL_POSITION_NED: logged now, sent with the next _publish_batch."""
        packet = mavlink_io.encode_local_position(self.mav, s.t, s.r, s.v)
        self._unsent.append((k, packet))
        self._tlog_write(s.t, packet)

    def _publish_batch(self) -> None:
        link = self.links["leader_out"]
        now = time.time()  # before the first send, so no latency reads negative
        for k, _ in self._unsent:
            link["send_times"][k] = now
        datagram = b"".join(packet for _, packet in self._unsent)  # MAVLink packets back to back
        for addr in self.followers:
            netio.send(self.mavsock, datagram, addr, self.faults)
        link["sent"] += len(self._unsent)
        self._unsent.clear()

    def _poll_gcs(self) -> None:
        if self.gcs_sock is None:
            return
        while True:
            try:
                buf, addr = self.gcs_sock.recvfrom(4096, socket.MSG_DONTWAIT)
            except (BlockingIOError, ConnectionRefusedError):
                return
            except OSError:
                self._fault("gcs_socket_error")
                return
            for msg in self._parse(self.gcs_parser, buf):
                self.links["gcs"]["received"] += 1
                for reply in self.gcs.handle(msg):
                    self._send_gcs(reply, addr, None)

    def _send_gcs(self, packet: bytes, addr, t: float | None) -> None:
        if t is not None:
            self._tlog_write(t, packet)
        if addr is not None and self.gcs_sock is not None:
            if netio.send(self.gcs_sock, packet, addr, self.faults):
                self.links["gcs"]["sent"] += 1

    # --- one control period ----------------------------------------------------------------
    def _follower_command(self, t: float, s: xplane.SimState):
        """Eq. 30 from the newest leader sample; the last slot, held, while the leader is lost."""
        event = self.tracker.update(t)
        if event:
            self._announce(t, event)
        leader = self.tracker.latest
        if self.tracker.lost or leader is None:
            if self._hold is None:
                self._hold = s.r  # no formation command yet: hold where we are
            return self._hold, (0.0, 0.0, 0.0)
        r_l = formation.extrapolate(leader.r, leader.v, self.tracker.age(t)) if self.sc.law != "paper" else leader.r
        r_d, rdot_d = formation.command(self.i, t, self.sc.formation, r_l, leader.v)
        self._hold = r_d
        return r_d, rdot_d

    def _announce(self, t: float, event: str) -> None:
        age = self.tracker.age(t)
        if event == "leader_lost":
            text = f"V{self.i} leader lost {age:.2f}s: holding slot"
            severity = mavlink_io.mavlink2.MAV_SEVERITY_WARNING
        else:
            text = f"V{self.i} leader back: rejoining"
            severity = mavlink_io.mavlink2.MAV_SEVERITY_INFO
        print(f"[ctrl{self.i}] t = {t:.3f} s: {text}", file=sys.stderr, flush=True)
        self._send_gcs(mavlink_io.pack(self.mav, self.mav.statustext_encode(severity, text.encode())), self.gcs_addr, t)

    def _control(self, k: int, s: xplane.SimState):
        """The laws for frame k: (output, command r_d, time t)."""
        t0 = time.perf_counter()
        t = s.t if not self.lockstep else k / self.rate
        self._own_t = t
        if self.i == 1:
            r_d, rdot_d = formation.command(1, t, self.sc.formation)
        else:
            r_d, rdot_d = self._follower_command(t, s)
        out = self.ctrl.step(VehicleState(t, s.r, s.v, s.R, s.w), Command(r_d, rdot_d))
        self.timing["control"] += time.perf_counter() - t0
        return out, r_d, t

    def _log(self, k: int, s: xplane.SimState, out, r_d, t: float) -> None:
        """Raw row, telemetry and status for frame k: done while the sim steps the next frame.
        Derived columns (degrees, tilt, slot error) are computed after the flight."""
        t0 = time.perf_counter()
        if self._rows is not None:
            self._rows.write(trajectory.pack_raw(t, self.i, s.r, s.v, s.euler_ned, s.w, out.throttles, out.f, r_d))
        packets = self.gcs.telemetry(k, s)
        if packets:
            self._tlog_write(t, packets)
            for packet in packets:
                self._send_gcs(packet, self.gcs_addr, None)
        if k % STATUS_EVERY == 0:
            err = math.dist(formation.desired_slot(self.i, t, self.sc.formation), s.r)
            self.status({"vehicle": self.i, "frame": k, "t": t, "slot_error_m": err})
        self.frames = k + 1
        self.timing["log"] += time.perf_counter() - t0

    # --- flights ---------------------------------------------------------------------------
    def fly_lockstep(self, lane: lanes.Member | None = None) -> None:
        """The whole flight in lockstep; with a lane, batch by batch in turns (bridge/lanes.py)."""
        self._cpu0 = time.process_time()
        self._lane = lane
        self.simlink.subscribe()
        last = self.sc.periods
        step = lane.batch if lane else last + 1
        if lane:  # a batch's samples come in one datagram
            self._leader_bufsize = max(self._leader_bufsize, lane.batch * mavlink_io.LPN_PACKET_MAX)
        for n, start in enumerate(range(0, last + 1, step)):
            end = min(last, start + step - 1)
            if lane:
                t0 = time.perf_counter()
                if self.i == 1:
                    lane.reports.wait(lane.followers, n - lanes.AHEAD + 1)
                else:
                    self._wait_leader_frame(end)  # the whole batch's samples are here: no waiting in turn
                lane.turn.take()
                self.timing["lane_wait"] += time.perf_counter() - t0
            for k in range(start, end + 1):
                self._lockstep_period(k, last, lane is None)
            if lane:
                lane.turn.give()
                if self.i == 1:
                    t0 = time.perf_counter()
                    self._publish_batch()
                    self.timing["leader_link"] += time.perf_counter() - t0
                else:
                    lane.reports.report(self.i, n)

    def _lockstep_period(self, k: int, last: int, publish: bool) -> None:
        """Frame k: the leader's position goes out at once when `publish`, else with its batch."""
        s = self.simlink.state_for(k)
        if self.i != 1:
            t0 = time.perf_counter()
            self._leader_lockstep(k)
            self.timing["leader_link"] += time.perf_counter() - t0
        out, r_d, t = self._control(k, s)
        if k < last:
            self.simlink.send_throttles(k, out.throttles)  # first: the sim steps while we do the rest
        if self.i == 1:
            t0 = time.perf_counter()
            self._leader_position(k, s)
            if publish:
                self._publish_batch()
            self.timing["leader_link"] += time.perf_counter() - t0
        self._log(k, s, out, r_d, t)
        if k % 9 == 0:
            self._poll_gcs()

    def fly_realtime(self) -> None:
        self._cpu0 = time.process_time()
        self.simlink.subscribe()
        last_t = -1.0
        k = 0
        silent_since = time.monotonic()
        while True:
            s = self.simlink.recv(0.5)
            if s is None:
                if time.monotonic() - silent_since > GIVE_UP_S:
                    raise LinkTimeout(f"vehicle {self.i}: sim node {self.sim[0]}:{self.sim[1]} silent "
                                      f"for {GIVE_UP_S:.0f} s")
                self.simlink.subscribe()
                continue
            silent_since = time.monotonic()
            if s.t <= last_t:
                self._fault("stale_state")
                continue
            last_t = s.t
            k = xplane.frame_index(s.t, self.rate)
            self.simlink.received(k)
            if self.i == 1:
                self._leader_position(k, s)
                self._publish_batch()
            else:
                self._own_t = s.t
                self._leader_realtime()
            out, r_d, t = self._control(k, s)
            self.simlink.send_throttles(k, out.throttles)
            self._log(k, s, out, r_d, t)
            self._poll_gcs()
            if k >= self.sc.periods:
                if self.i != 1:
                    self._drain_leader(END_GRACE_S)  # the leader's last sample may still be on its way
                    self.links["leader_in"]["undelivered_at_end"] = len(self._schedule)
                return

    def report(self, interrupted: bool = False, error: str | None = None) -> dict:
        self.links["leader_in"]["injected_loss"] = self.leader_faults.lost
        self.links["sim"]["injected_loss"] = self.simlink.link_faults.lost if self.simlink.link_faults else 0
        if self.verifier is not None:
            self.faults.update({f"signing_{k}": v for k, v in self.verifier.rejected.items()})
        return {"vehicle": self.i, "frames": self.frames, "faults": dict(self.faults), "links": self.links,
                "events": [dict(e, vehicle=self.i) for e in self.tracker.events],
                "gcs_requests": self.gcs.requests, "interrupted": interrupted, "error": error,
                "cpu_s": None if self._cpu0 is None else time.process_time() - self._cpu0,
                "timing_s": dict(self.timing, **{f"sim_{k}": v for k, v in self.simlink.timing.items()}),
                "lane": None if self._lane is None else {"batch": self._lane.batch, "cpus": lanes.usable_cpus()}}

    def close(self) -> None:
        if self._rows is not None:
            self._rows.close()
        if self._tlog is not None:
            self._tlog.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m controllers.node", description="One vehicle's controller node.")
    p.add_argument("--vehicle", type=int, required=True, help="vehicle number = MAVLink system id (1 leads)")
    p.add_argument("--sim", default=None, help="the sim node, HOST:PORT (the launcher sends it in GO)")
    p.add_argument("--scenario", default=str(scenario_mod.DEFAULT_SCENARIO), help="scenario TOML")
    p.add_argument("--out", default=None, help="folder for vehicle<N>.rows / .tlog / .json")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default loopback only)")
    p.add_argument("--realtime", action="store_true", help="follow the sim's clock instead of lockstep")
    p.add_argument("--gcs", default="none", help="udpout:HOST:PORT of a ground station, or none")
    p.add_argument("--followers", default="", help="comma-separated follower HOST:PORT (leader)")
    p.add_argument("--announce", action="store_true", help="print READY, then read GO {json} on stdin")
    p.add_argument("--sign-key", default=None, help="MAVLink 2 signing: a 32-byte key file, or a passphrase file")
    a = p.parse_args(argv)
    tag = f"[ctrl{a.vehicle}]"
    try:
        sc = scenario_mod.load(a.scenario)
        if a.sim is None and not a.announce:
            raise netio.EndpointError("--sim HOST:PORT is needed when no launcher sends it")
        sim_addr = netio.parse_hostport(a.sim, "--sim") if a.sim else None
        gcs_addr = netio.parse_gcs(a.gcs)
        xp_sock = netio.udp_socket(a.bind, 0)
        mav_sock = netio.udp_socket(a.bind, 0, kernel_timestamps=True)
        key = load_key(a.sign_key) if a.sign_key else None
    except (scenario_mod.ScenarioError, netio.EndpointError, SigningError) as exc:
        print(f"{tag} error: {exc}", file=sys.stderr)
        return 2
    peers = {"followers": [netio.parse_hostport(f, "--followers") for f in a.followers.split(",") if f],
             "gcs": gcs_addr, "epoch_us": int(time.time() * 1e6), "lane": None}
    if a.announce:
        host, port = mav_sock.getsockname()
        print(f"READY {host} {port} {xp_sock.getsockname()[1]}", flush=True)
        line = sys.stdin.readline()
        if not line.startswith("GO "):
            print(f"{tag} error: expected a GO line on stdin, got {line[:40]!r}", file=sys.stderr)
            return 2
        go = json.loads(line[3:])
        peers.update({k: go[k] for k in ("followers", "gcs", "epoch_us", "lane") if k in go})
        if go.get("sim"):
            sim_addr = tuple(go["sim"])
        if peers["lane"]:
            try:
                peers["lane"] = lanes.Member.from_go(a.vehicle, peers["lane"], GIVE_UP_S)
            except (KeyError, TypeError, ValueError) as exc:
                print(f"{tag} error: the GO line's lane entry is malformed ({exc!r})", file=sys.stderr)
                return 2
    gcs_sock = netio.udp_socket(a.bind, 0) if peers["gcs"] else None

    def status(d):
        print("STATUS " + json.dumps(d), flush=True)

    signal.signal(signal.SIGTERM, _raise_stop)
    signal.signal(signal.SIGINT, _raise_stop)
    node = None
    interrupted, error, rc = False, None, 0
    try:
        node = ControllerNode(a.vehicle, sc, xp_sock=xp_sock, mav_sock=mav_sock, sim_addr=sim_addr,
                              followers=[tuple(f) for f in peers["followers"]],
                              gcs_sock=gcs_sock,
                              gcs_addr=tuple(peers["gcs"]) if peers["gcs"] else None,
                              out_dir=Path(a.out) if a.out else None, lockstep=not a.realtime,
                              epoch_us=int(peers["epoch_us"]), status=status, sign_key=key)
        runtime.start_flight()
        if a.realtime:
            node.fly_realtime()
        else:
            node.fly_lockstep(peers["lane"])
    except Stop:
        interrupted = True
    except (LinkTimeout, lanes.LaneError) as exc:
        error, rc = str(exc), 3
        print(f"{tag} error: {exc}", file=sys.stderr, flush=True)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        runtime.end_flight()
        if node is not None:
            node.close()
            if a.out:
                (Path(a.out) / f"vehicle{a.vehicle}.json").write_text(json.dumps(node.report(interrupted, error)) + "\n")
        for s in (xp_sock, mav_sock, gcs_sock):
            if s is not None:
                s.close()
    if rc == 0 and not interrupted:
        print("DONE", flush=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
