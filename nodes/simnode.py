"""The sim node: one JSBSim multirotor behind X-Plane's UDP, as the paper's X-Plane.

    python -m nodes.simnode [--port 49000]        # one vehicle, realtime, for any X-Plane client

It takes throttles as DATA record 25 or as DREF of sim/flightmodel/engine/ENGN_thro_use[n],
streams its state as DATA (records 1, 16, 17, 20, 21, 26) to every client that sent a DSEL
(X-Plane's "select data output"), and answers RREF subscriptions at the asked rate.

In lockstep (the launcher's default) nothing moves until a throttle frame arrives: each
frame advances the FDM exactly one control period and is answered with the new state; a
repeated frame is answered again without stepping, an out-of-order one is dropped and
counted. In realtime it steps at the control rate against a monotonic deadline and the
latest throttle wins.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import select
import socket
import sys
import time
from collections import Counter, deque
from pathlib import Path

from aircraft import model as aircraft_model
from bridge import compiled, frames, netio, overrun, runtime, stamps, xplane
from bridge.faults import LinkFaults, LinkFaultSpec
from controllers.sensors import SensorFault, SensorSpec, SensorSuite, Truth
from nodes import sensorwire
from nodes.fdm import FdmDiverged, FdmError, Multirotor


class SimNode:
    def __init__(
        self,
        fdm: Multirotor,
        sock,
        *,
        control_rate_hz: float,
        lockstep: bool,
        log=None,
        link_faults: LinkFaults | None = None,
        motor_failures: tuple[tuple[float, int], ...] = (),
        sensors: SensorSuite | None = None,
    ):
        """`sensors`: the vehicle's sensor models; its readings go out with every state."""
        substeps = (1.0 / control_rate_hz) / fdm.dt
        if abs(substeps - round(substeps)) > 1e-9:
            raise ValueError(
                f"FDM rate {1 / fdm.dt} Hz is not an integer multiple of the control rate {control_rate_hz} Hz"
            )
        self.fdm, self.sock = fdm, sock
        self.rate = control_rate_hz
        self.substeps = int(round(substeps))
        self.lockstep = lockstep
        self.owner: tuple[str, int] | None = None  # when set, only it may command throttles
        self.link_faults = link_faults if link_faults is not None and link_faults.spec.active else None
        self.stepping = True
        self.k = 0  # control periods flown
        # (first period, rotor) of each motor failure, in time order: the rotor stops from that period on
        self._failures = sorted((int(round(t * control_rate_hz)), r) for t, r in motor_failures)
        self.failures_done: list[dict] = []
        self.diverged_at_s: float | None = None  # when the FDM left any physical range
        self.subscribers: list[tuple[str, int]] = []  # DSEL clients
        # A client in this same process (a pack's controller): the datagrams it sends come in
        # `inbox`, as (bytes, its address), and those for its address go to `local[1]`: the
        # same X-Plane datagrams, handed over without a system call (see local_client)
        self.inbox: deque[tuple[bytes, tuple[str, int]]] = deque()
        self.local: tuple[tuple[str, int], deque[bytes]] | None = None
        self.rrefs: dict[tuple[str, int], dict[int, tuple[str, int]]] = {}  # addr -> index -> (name, every n ticks)
        self.throttles = list(fdm.state().throttles)
        self.counts: Counter = Counter()
        self.faults: Counter = Counter()
        self.links: dict[tuple[str, int], dict] = {}  # by peer address; "host:port" in the report
        self._logged: set[str] = set()
        self._log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self._state_packet = b""
        self._flat: tuple = ()
        self._t0 = time.monotonic()
        self.tick_lateness: list[float] = []
        self.tick_starts: list[float] = []
        self._missed = 0  # realtime ticks that lost their slot
        self._window_late = 0.0  # the worst lateness since the last tick report, s
        # where the time goes (s, summed): socket wait, decoding input, FDM, state encoding, sending
        self.timing = {"wait": 0.0, "decode": 0.0, "fdm": 0.0, "encode": 0.0, "send": 0.0}
        self._cpu0: float | None = None
        self.sensors = sensors
        self._g0 = fdm.model.world.g0_m_s2
        self._imu = (fdm.specific_force(), fdm.state().w)  # before the first period: the state at rest
        self._refresh()

    # --- bookkeeping -------------------------------------------------------------------
    def _fault(self, kind: str, detail: str) -> None:
        self.faults[kind] += 1
        if kind not in self._logged:  # once per kind, so a storm cannot flood the log
            self._logged.add(kind)
            self._log(f"sim: dropped input ({kind}): {detail}")

    def _link(self, addr) -> dict:
        link = self.links.get(addr)
        if link is None:
            link = self.links[addr] = {"received": 0, "sent": 0, "recv_us": {}, "send_us": {}}
        return link

    def _refresh(self) -> None:
        t0 = time.perf_counter()
        self._flat = self.fdm.flat_state()
        self._state_packet = xplane.encode_state_flat(self._flat[0], time.monotonic() - self._t0, *self._flat[1:])
        if self.sensors is not None:
            self._state_packet += self._sense()
        self.timing["encode"] += time.perf_counter() - t0

    def _sense(self) -> bytes:
        """This period's sensor readings, as the records that follow the state."""
        assert self.sensors is not None
        t, r, v, euler, _, _, _ = self._flat
        t = self.k / self.rate  # the period's own time (the FDM's clock counts substeps)
        R = frames.attitude_enu_from_euler_ned(*euler)
        f, w = self._imu
        rd = self.sensors.sample(self.k, Truth(t, r, v, R, w, f))
        return sensorwire.records(rd, self._g0)

    @property
    def _state(self) -> xplane.SimState:
        """The state as the RREF datarefs read it (built only when a client subscribed)."""
        return xplane.SimState(*self._flat)

    # --- input -------------------------------------------------------------------------
    def handle(self, buf: bytes, addr) -> None:
        kind = xplane.packet_kind(buf)
        try:
            if kind == "DATA":
                self._on_data(buf, addr)
            elif buf[:4] == b"DSEL":
                self._on_dsel(buf, addr)
            elif kind == "RREF":
                self._on_rref(buf, addr)
            elif kind == "DREF":
                if self._from_owner(addr):
                    self._on_dref(buf)
            else:
                self._fault("unknown_packet", f"{len(buf)} bytes from {addr[0]}:{addr[1]}")
        except xplane.XPlaneDecodeError as exc:
            self._fault(exc.kind, str(exc))

    def _apply(self, thr) -> None:
        clipped = False
        for i, x in enumerate(thr[: len(self.throttles)]):
            if x is None:
                continue
            if x < 0.0 or x > 1.0:
                clipped = True
                x = min(1.0, max(0.0, x))
            self.throttles[i] = x
        if clipped:
            self._fault("throttle_clipped", "throttle outside [0, 1] clipped")
        self.fdm.set_throttles(self.throttles)

    def _from_owner(self, addr) -> bool:
        if self.owner is None or tuple(addr) == self.owner:
            return True
        self._fault("input_from_stranger", f"throttles from {addr[0]}:{addr[1]}, not from the controller")
        return False

    def _on_data(self, buf, addr) -> None:
        t0 = time.perf_counter()
        t, thr = xplane.decode_throttles(buf, len(self.throttles))
        self.timing["decode"] += time.perf_counter() - t0
        if not self._from_owner(addr):
            return
        if self.link_faults is not None and t is not None:
            fates = self.link_faults.fate_of_copy(xplane.frame_index(t, self.rate), t)
            if not fates:
                return  # lost on the way in
            if len(fates) > 1:
                self._on_data_accepted(t, thr, addr)  # duplicated: it arrives twice
        self._on_data_accepted(t, thr, addr)

    def _count_frame(self, k: int | None, addr) -> None:
        """A throttle frame taken from addr: counted, and its first arrival timed."""
        self.counts["throttle_frames"] += 1
        link = self._link(addr)
        if k is not None and k not in link["recv_us"]:
            link["received"] += 1
            link["recv_us"][k] = netio.now_us()

    def _on_data_accepted(self, t, thr, addr) -> None:
        k = xplane.frame_index(t, self.rate) if t is not None else None
        self._count_frame(k, addr)
        if not self.stepping:
            return  # the flight is over: nothing moves any more
        if not self.lockstep or t is None:
            self._apply(thr)  # latest throttle wins
            return
        if k == self.k:
            self._apply(thr)
            self._advance()
            self._publish()
        elif k == self.k - 1:
            self.counts["repeated_frames"] += 1  # our state reply was lost: answer again, do not step
            self._publish(repeat=True)
        else:
            self._fault("frame_out_of_order", f"frame {k} while at frame {self.k}")

    def _on_dsel(self, buf, addr) -> None:
        if self._cpu0 is None:
            self._cpu0 = time.process_time()  # the flight starts with the first subscription
        xplane.decode_dsel(buf)  # every client gets the whole state; a malformed DSEL is counted
        self.counts["dsel"] += 1
        link = self._link(addr)
        if addr not in self.subscribers:
            self.subscribers.append(addr)
            link["sent"] += 1
            link["send_us"][self.k] = netio.now_us()
        self._send(self._state_packet, addr)  # the current state at once: lockstep's frame 0

    def _on_rref(self, buf, addr) -> None:
        freq, index, name = xplane.decode_rref_request(buf)
        subs = self.rrefs.setdefault(addr, {})
        if freq == 0:
            subs.pop(index, None)
            return
        if not xplane.is_readable(name):
            raise xplane.XPlaneDecodeError("unknown_dataref", f"RREF of unknown dataref {name!r}")
        subs[index] = (name, max(1, int(round(self.rate / freq))))

    def _on_dref(self, buf) -> None:
        value, name = xplane.decode_dref(buf)
        base, idx = xplane.split_index(name)
        if base not in xplane.THROTTLE_DATAREFS:
            raise xplane.XPlaneDecodeError("unknown_dataref", f"DREF of a dataref the sim does not take: {name!r}")
        thr: list = [None] * len(self.throttles)
        if idx is None:
            thr = [value] * len(self.throttles)
        elif 0 <= idx < len(thr):
            thr[idx] = value
        else:
            raise xplane.XPlaneDecodeError("dataref_index", f"DREF index {idx} out of range")
        self._apply(thr)

    # --- output ------------------------------------------------------------------------
    def _send(self, data: bytes, addr) -> None:
        local = self.local
        if local is not None and addr == local[0]:
            local[1].append(data)
            self.counts["sent"] += 1
        elif netio.send(self.sock, data, addr, self.faults):
            self.counts["sent"] += 1

    def local_client(self, addr: tuple[str, int]) -> deque[bytes]:
        """Hand what this sim sends to `addr` (a client in this same process) to the deque
        returned, instead of its socket; the client puts what it sends in `inbox`. Every
        other client still talks to the socket, which drain() reads once `inbox` is empty."""
        self.local = (addr, deque())
        return self.local[1]

    def _advance(self) -> None:
        t0 = time.perf_counter()
        if self._failures and self.k >= self._failures[0][0]:
            self._fail_motors()
        if self.diverged_at_s is None:
            if self.sensors is not None:
                self._imu = self.fdm.step_sensed(self.substeps)
            else:
                self.fdm.step(self.substeps)
        self.timing["fdm"] += time.perf_counter() - t0
        self.k += 1
        try:
            self._refresh()
        except FdmDiverged as exc:
            self._wreck(str(exc))

    def _wreck(self, why: str) -> None:
        """The FDM diverged (a crashed vehicle, in practice): the flight goes on for the rest of
        the fleet, and this vehicle stays where its last physical state left it, at rest."""
        if self.diverged_at_s is None:
            self.diverged_at_s = self.k / self.rate
            self._log(f"sim: {why}; the vehicle is held at its last physical state from now on")
        t, r, _, euler, _, geo, thr = self._flat
        t = self.k * self.substeps * self.fdm.dt  # as the FDM's own clock counts
        self._flat = (t, r, (0.0, 0.0, 0.0), euler, (0.0, 0.0, 0.0), geo, (0.0,) * len(thr))
        self._state_packet = xplane.encode_state_flat(self._flat[0], time.monotonic() - self._t0, *self._flat[1:])
        if self.sensors is not None:  # at rest where it lies: the IMU feels gravity's reaction
            R = frames.attitude_enu_from_euler_ned(*euler)
            self._imu = (tuple(self._g0 * R[2][j] for j in range(3)), (0.0, 0.0, 0.0))  # type: ignore[assignment]
            self._state_packet += self._sense()

    def _fail_motors(self) -> None:
        while self._failures and self.k >= self._failures[0][0]:
            _, rotor = self._failures.pop(0)
            self.fdm.fail_rotor(rotor)
            t = self.k / self.rate
            self.failures_done.append({"t_s": round(t, 6), "event": "motor_failure", "rotor": rotor})
            self._log(f"sim: motor failure injected: rotor {rotor} gives no thrust from t = {t:.3f} s")

    def _publish(self, repeat: bool = False) -> None:
        t0 = time.perf_counter()
        for addr in self.subscribers:
            if not repeat:
                link = self.links.get(addr) or self._link(addr)
                link["sent"] += 1
                link["send_us"][self.k] = netio.now_us()
            self._send(self._state_packet, addr)
        if repeat or not self.rrefs:
            self.timing["send"] += time.perf_counter() - t0
            return
        state = self._state  # built only for RREF clients
        for addr, subs in self.rrefs.items():
            pairs = []
            for index, (name, every) in subs.items():
                if self.k % every == 0:
                    v = xplane.dataref_value(name, state, t=state.t, throttles_cmd=tuple(self.throttles))
                    if v is not None:
                        pairs.append((index, v))
            if pairs:
                self._send(xplane.encode_rref_reply(pairs), addr)
        self.timing["send"] += time.perf_counter() - t0

    # --- loops -------------------------------------------------------------------------
    def run_lockstep(self) -> None:
        timing, clock, recv, fast = self.timing, time.perf_counter, self.sock.recvfrom, self._lockstep_frame
        while True:
            t0 = clock()
            buf, addr = recv(2048)
            t1 = clock()
            timing["wait"] += t1 - t0
            if not fast(buf, addr):
                self.handle(buf, addr)

    def _lockstep_frame(self, buf: bytes, addr) -> bool:
        """The next throttle frame from the owner (the hot path's handle(): see _owner_frame),
        with no RREF client to serve: step and publish. False for anything else, which
        handle() then takes."""
        if self.rrefs or not self._owner_frame(buf, addr, self.k):
            return False
        self._advance()
        self._publish()
        return True

    def _owner_frame(self, buf: bytes, addr, frame: int | None = None) -> bool:
        """A throttle frame from the owner, with every throttle in [0, 1], no fault layer and
        the flight on (and, given `frame`, of that frame): counted, its first arrival timed and
        its throttles put in place (realtime: for the next tick, the latest wins), as handle()
        does, in fewer calls (the flight's hot path). False for anything else, which handle()
        then takes."""
        t0 = time.perf_counter()
        decoded = xplane.decode_lockstep_frame(buf)
        if decoded is None or addr != self.owner or self.link_faults is not None or not self.stepping:
            return False
        t, thr = decoded
        if len(self.throttles) != xplane.THROTTLE_SLOTS:
            thr = thr[: len(self.throttles)]  # the airframe's own slots; the rest are ignored
        k = xplane.frame_index(t, self.rate)
        if (frame is not None and k != frame) or min(thr) < 0.0 or max(thr) > 1.0:  # every value is finite here
            return False
        self.timing["decode"] += time.perf_counter() - t0
        # _count_frame, inlined (every period)
        self.counts["throttle_frames"] += 1
        link = self.links.get(addr) or self._link(addr)
        stamped = link["recv_us"]
        if k not in stamped:
            link["received"] += 1
            stamped[k] = netio.now_us()
        self.throttles[:] = thr
        self.fdm.set_throttles(thr)
        return True

    def wait_for_subscriber(self) -> None:
        while not self.subscribers:
            buf, addr = self.sock.recvfrom(2048)
            self.handle(buf, addr)

    def run_realtime(self, duration_s: float | None = None, on_ticks=None, load_s: float = 0.0) -> None:
        """Step at the control rate against a monotonic deadline. Every REPORT_EVERY ticks,
        on_ticks(ticks, missed, worst lateness of the window in ms) (bridge/overrun.py). load_s
        of extra CPU work per tick rehearses a slower host."""
        period = 1.0 / self.rate
        last = None if duration_s is None else int(round(duration_s * self.rate))
        deadline = time.monotonic() + period
        while last is None or self.k < last:
            now = time.monotonic()
            wait = deadline - now
            if wait > 0:
                ready, _, _ = select.select([self.sock], [], [], wait)
                if ready:
                    self.drain()
                continue
            self.tick(deadline, now, on_ticks, load_s)
            deadline = self.next_deadline(deadline, now)

    def tick(self, deadline: float, now: float, on_ticks=None, load_s: float = 0.0) -> None:
        """Realtime: one tick due at `deadline`, started at `now` (both time.monotonic(), s):
        its lateness counted, the FDM stepped one period and the state sent."""
        period = 1.0 / self.rate
        late = now - deadline
        self.tick_lateness.append(late)
        self.tick_starts.append(now)
        self._missed += late >= period
        self._window_late = max(self._window_late, late)
        self._advance()
        self._publish()
        if load_s:
            _burn(load_s)
        if on_ticks is not None and len(self.tick_lateness) % overrun.REPORT_EVERY == 0:
            on_ticks(len(self.tick_lateness), self._missed, 1e3 * self._window_late)
            self._window_late = 0.0

    def next_deadline(self, deadline: float, now: float) -> float:
        """The deadline after `deadline`; far behind (a suspended machine) it starts afresh
        from `now` instead of sprinting to catch up."""
        period = 1.0 / self.rate
        deadline += period
        if now - deadline > 5 * period:
            self.counts["resync"] += 1
            deadline = now + period
        return deadline

    def idle(self) -> None:
        """After the flight: keep answering (RREF, DSEL) without stepping, until stopped."""
        self.stepping = False
        self.run_lockstep()

    def drain(self, until_step: bool = False, sockets: bool = True) -> None:
        """Take every datagram queued (the in-memory inbox first, then the socket), without
        waiting; with `until_step`, stop once the FDM has stepped (a pack in lockstep: the
        frame its controller just sent), and so not pay for an empty read each period. What
        is left waits for the next drain. `sockets` False: the inbox only (a realtime pack
        reads the socket, where only other X-Plane clients write, every few ticks)."""
        fast = self._lockstep_frame if self.lockstep else self._owner_frame
        k, inbox = self.k, self.inbox
        while True:
            if inbox:
                buf, addr = inbox.popleft()
            elif not sockets:
                return
            else:
                try:
                    buf, addr = self.sock.recvfrom(2048, socket.MSG_DONTWAIT)
                except BlockingIOError:
                    return
            if not fast(buf, addr):
                self.handle(buf, addr)
            if until_step and self.k != k:
                return

    def report(self) -> dict:
        lat = sorted(self.tick_lateness)
        period = 1.0 / self.rate
        intervals = sorted(b - a for a, b in itertools.pairwise(self.tick_starts))
        return {
            "timing_s": self.timing,
            "cpu_s": None if self._cpu0 is None else time.process_time() - self._cpu0,
            "compiled": compiled.wire is not None,  # its datagrams through bridge/_wire.c, or Python's paths alone
            "tick_interval_ms": None
            if not intervals
            else {
                "p50": 1e3 * intervals[len(intervals) // 2],
                "p99": 1e3 * intervals[int(0.99 * (len(intervals) - 1))],
                "max": 1e3 * intervals[-1],
            },
            # a tick missed its deadline when it started a whole period late (its slot was lost)
            "missed_deadlines": sum(1 for x in lat if x >= period),
            "ticks": len(lat),
            "missed_at_ticks": [k for k, x in enumerate(self.tick_lateness) if x >= period][:50],
            "tick_intervals_us": [round(1e6 * (b - a)) for a, b in itertools.pairwise(self.tick_starts)],
            "frames": self.k,
            "t_s": self.k / self.rate,
            "motor_failures": self.failures_done,
            "sensor_events": [] if self.sensors is None else self.sensors.events,
            "diverged_at_s": self.diverged_at_s,
            "counts": dict(self.counts),
            "faults": dict(self.faults),
            "links": {
                f"{a[0]}:{a[1]}": dict(v, recv_us=stamps.pack(v["recv_us"]), send_us=stamps.pack(v["send_us"]))
                for a, v in self.links.items()
            },
            "injected_loss": self.link_faults.lost if self.link_faults else 0,
            "tick_lateness_ms": None
            if not lat
            else {"p50": 1e3 * lat[len(lat) // 2], "p99": 1e3 * lat[int(0.99 * (len(lat) - 1))], "max": 1e3 * lat[-1]},
        }


def _vec(text: str, what: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise ValueError(f"{what} must be three numbers x,y,z, got {text!r}") from None
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise ValueError(f"{what} must be three finite numbers x,y,z, got {text!r}")
    return (v[0], v[1], v[2])


def _burn(seconds: float) -> None:
    """Busy CPU work for `seconds` (a slower host, rehearsed)."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def _motor_failure(text: str, airframe: str) -> tuple[float, int]:
    """'R@T' as (T s, rotor R), R among the airframe's rotors."""
    rotor, at, t = text.partition("@")
    try:
        r, t_s = int(rotor), float(t)
    except ValueError:
        raise ValueError(f"expected R@T (rotor number @ time in s), got {text!r}") from None
    n = len(aircraft_model.load(airframe).rotors)
    if not at or not 1 <= r <= n or not (math.isfinite(t_s) and t_s >= 0):
        raise ValueError(f"expected R@T with R in 1..{n} (the {airframe}'s rotors) and T >= 0 s, got {text!r}")
    return (t_s, r)


def scenario_args(
    sc, vehicle: int, *, bind: str, realtime: bool, tick_load_ms: float = 0.0, report: Path | None = None
) -> list[str]:
    """The command line of vehicle's sim node in scenario sc (sil.scenario.Scenario): the
    one mapping from a scenario to a sim node, used by the launcher and by packs (sil/pack.py)."""
    wind = ",".join(repr(c) for c in sc.wind.velocity_enu())
    args = [
        "--port",
        "0",
        "--bind",
        bind,
        "--vehicle",
        str(vehicle),
        # "=" so that a leading minus sign is not read as an option
        "--initial=" + ",".join(repr(c) for c in sc.initial_position(vehicle)),
        f"--origin={sc.origin_lat_deg!r},{sc.origin_lon_deg!r}",
        f"--wind={wind}",
        "--control-rate",
        repr(sc.control_rate_hz),
        "--fdm-rate",
        repr(sc.fdm_rate_hz),
        "--turbulence",
        sc.wind.turbulence,
        "--seed",
        str(sc.seed * 1000 + vehicle),
        "--in-loss",
        repr(sc.sim_link.loss),
        "--in-duplicate",
        repr(sc.sim_link.duplicate),
        "--airframe",
        sc.airframe(vehicle),
    ]
    if report is not None:
        args += ["--report", str(report)]
    args += [f"--motor-failure={rotor}@{at!r}" for at, rotor in sc.motor_failures_for(vehicle)]
    spec = sc.sensors_for(vehicle)
    if spec.active:
        args.append("--sensors=" + sensors_arg(spec, sc.seed, sc.sensor_faults_for(vehicle)))
    args += (
        ["--start-on-subscribe", "--duration", repr(sc.duration_s), f"--tick-load-ms={tick_load_ms!r}"]
        if realtime
        else ["--lockstep"]
    )
    return args


def sensors_arg(spec: SensorSpec, seed: int, faults: tuple[SensorFault, ...] = ()) -> str:
    """--sensors' JSON: the vehicle's sensors, the scenario's seed and its sensor faults."""
    return json.dumps({"spec": spec.to_dict(), "seed": seed, "faults": [list(f) for f in faults]})


def _sensors(text: str, vehicle: int, control_rate_hz: float) -> SensorSuite | None:
    if not text:
        return None
    try:
        d = json.loads(text)
        spec = SensorSpec.from_dict(d["spec"])
        faults = tuple(SensorFault(float(at), str(kind), value) for at, kind, value in d.get("faults", []))
        return SensorSuite(spec, int(d["seed"]), vehicle, control_rate_hz, faults)
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"--sensors: not a sensor description ({type(exc).__name__}: {exc})") from None


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m nodes.simnode", description="A JSBSim multirotor behind X-Plane's UDP.")
    p.add_argument("--port", type=int, default=49000, help="UDP port (X-Plane's 49000; 0 picks a free one)")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default loopback only)")
    p.add_argument("--lockstep", action="store_true", help="advance only on throttle frames (the launcher's mode)")
    p.add_argument("--initial", default="0,0,2", help="initial position x,y,z in m, ENU (default 0,0,2: in the air)")
    p.add_argument("--yaw-deg", type=float, default=0.0, help="initial yaw, deg from east, CCW")
    p.add_argument("--origin", default="-23.2102,-45.8757", help="lat,lon of the local origin, deg")
    p.add_argument("--wind", default="0,0,0", help="constant wind (air velocity) east,north,up in m/s")
    p.add_argument("--turbulence", default="none", choices=("none", "light", "moderate", "severe"))
    p.add_argument("--seed", type=int, default=0, help="seed of the turbulence")
    p.add_argument("--in-loss", type=float, default=0.0, help="fault layer: probability a throttle frame is lost")
    p.add_argument("--in-duplicate", type=float, default=0.0, help="fault layer: probability it arrives twice")
    p.add_argument("--control-rate", type=float, default=90.0, help="control (frame) rate, Hz")
    p.add_argument("--fdm-rate", type=float, default=360.0, help="JSBSim rate, Hz (a multiple of the control rate)")
    p.add_argument("--vehicle", type=int, default=1, help="vehicle number (for logs)")
    p.add_argument(
        "--airframe",
        default=aircraft_model.DEFAULT_VEHICLE,
        help=f"the airframe, a folder of aircraft/ ({', '.join(aircraft_model.airframes())})",
    )
    p.add_argument(
        "--motor-failure",
        action="append",
        default=[],
        metavar="R@T",
        help="rotor R (1-based) gives no thrust from simulated time T (s); may be repeated",
    )
    p.add_argument(
        "--tick-load-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="realtime: burn MS of CPU after each tick, to rehearse a host that cannot keep up",
    )
    p.add_argument(
        "--sensors",
        default="",
        metavar="JSON",
        help='sensor models: {"spec": SensorSpec.to_dict(), "seed": N, "faults": [...]} (default: none, the truth)',
    )
    p.add_argument("--report", default=None, help="write a JSON report here on exit")
    p.add_argument("--announce", action="store_true", help="print 'READY host port' on stdout once bound")
    p.add_argument(
        "--await-go",
        action="store_true",
        help="after READY, read 'GO {json}' on stdin: the controller that alone may command throttles",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="realtime: stop the clock after this many simulated seconds (default: run until stopped)",
    )
    p.add_argument(
        "--start-on-subscribe",
        action="store_true",
        help="realtime: hold the clock at 0 until the first DSEL, so a fleet starts together",
    )
    return p


def build(a: argparse.Namespace, sock, log=None) -> SimNode:
    """The sim node that arguments `a` (parser()) describe, on socket `sock`. ValueError
    names a bad argument; FdmError a model that would not load."""
    try:
        lat, lon = (float(x) for x in a.origin.split(","))
    except ValueError:
        raise ValueError(f"--origin must be lat,lon in deg, got {a.origin!r}") from None
    if a.airframe not in aircraft_model.airframes():
        raise ValueError(
            f"--airframe: no airframe {a.airframe!r} (the airframes are {', '.join(aircraft_model.airframes())})"
        )
    if not (math.isfinite(a.tick_load_ms) and a.tick_load_ms >= 0):
        raise ValueError(f"--tick-load-ms must be a time >= 0 ms, got {a.tick_load_ms}")
    try:
        failures = tuple(_motor_failure(x, a.airframe) for x in a.motor_failure)
    except ValueError as exc:
        raise ValueError(f"--motor-failure: {exc}") from None
    initial, wind = _vec(a.initial, "--initial"), _vec(a.wind, "--wind")
    fdm = Multirotor(
        initial,
        origin_lat_deg=lat,
        origin_lon_deg=lon,
        fdm_rate_hz=a.fdm_rate,
        yaw_enu=math.radians(a.yaw_deg),
        vehicle=a.airframe,
    )
    fdm.set_wind(wind)
    fdm.set_turbulence(a.turbulence, a.seed)
    faults = LinkFaults(
        LinkFaultSpec(loss=a.in_loss, duplicate=a.in_duplicate), a.seed, 200 + a.vehicle, 1.0 / a.control_rate
    )
    return SimNode(
        fdm,
        sock,
        control_rate_hz=a.control_rate,
        lockstep=a.lockstep,
        link_faults=faults,
        motor_failures=failures,
        sensors=_sensors(a.sensors, a.vehicle, a.control_rate),
        log=log or (lambda m: print(f"[sim{a.vehicle}] {m}", file=sys.stderr, flush=True)),
    )


def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    try:
        sock = netio.udp_socket(a.bind, a.port)
    except netio.EndpointError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    runtime.stop_on_signals()
    node = None
    try:
        try:
            node = build(a, sock)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        host, port = sock.getsockname()
        if a.announce:
            print(f"READY {host} {port}", flush=True)
        if a.await_go:
            line = sys.stdin.readline()
            if not line.startswith("GO "):
                print(f"[sim{a.vehicle}] error: expected a GO line on stdin, got {line[:40]!r}", file=sys.stderr)
                return 2
            owner = json.loads(line[3:]).get("owner")
            node.owner = tuple(owner) if owner else None
        else:
            print(
                f"sim node: vehicle {a.vehicle} on udp {host}:{port}, {'lockstep' if a.lockstep else 'realtime'}",
                file=sys.stderr,
                flush=True,
            )
        runtime.start_flight()
        if a.lockstep:
            node.run_lockstep()
        else:
            if a.start_on_subscribe:
                node.wait_for_subscriber()
            # tick reports for the launcher's overrun watch, on the announce channel (stdout)
            on_ticks = (
                (lambda n, missed, late: print(f"TICKS {n} {missed} {late:.3f}", flush=True)) if a.announce else None
            )
            node.run_realtime(a.duration, on_ticks, a.tick_load_ms / 1e3)
            node.idle()
    except runtime.Stop:
        pass
    except (FdmError, ValueError) as exc:
        print(f"[sim{a.vehicle}] error: {exc}", file=sys.stderr, flush=True)
        return 1
    finally:
        runtime.ignore_signals()
        sock.close()
        if node is not None and a.report:
            Path(a.report).write_text(json.dumps(node.report()) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
