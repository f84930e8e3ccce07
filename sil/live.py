"""The live view (`python -m bridge.launch ... --view`): the fleet in Rerun's viewer as it flies.

The view is a ground station: every vehicle streams its telemetry to the view's UDP port
as it does to QGroundControl's (nodes/gcs_port.py: ATTITUDE and LOCAL_POSITION_NED at the
stream rate, 10 Hz of simulated time, and its STATUSTEXT notices), and this process draws
what it hears. With sensors, that is each vehicle's estimate, as a ground station sees it;
flight.rrd, written after the flight, has the truth.

It never stalls the fleet. The vehicles' sends do not wait for anyone (UDP), and this
process runs off every control loop, on the CPU the fleet leaves idle (SCHED_IDLE). Its bounded queue is its socket's receive
buffer (RCVBUF_BYTES): when the viewer falls behind, the kernel drops datagrams and counts
them (SO_RXQ_OVFL), and the count is reported. It wakes DRAW_HZ times a wall-clock second,
takes every datagram waiting and draws the newest state of the fleet once, so a lockstep
flight faster than that is shown at the viewer's pace (the frames in between are
`superseded`, and counted).

The live scene, ENU with Z up (m), draws the whole fleet in six log calls a frame, one
entity per kind (a call costs 0.2-0.5 ms here; one per vehicle and kind would not keep up
with 40): /world/vehicles (points, labelled), /world/trails (the last TRAIL_S of
positions), /world/bodies (each vehicle's arms, turned by its attitude), /world/slots
(each vehicle's slot on the scenario's formation), /world/lines (grey: each vehicle's
line to its slot; green: who hears whom), /plots/errors_m (I_a and the worst slot
error); and /world/leader_path, /events (the vehicles' notices).

Where there is a display the native viewer is started (it stays open after the flight);
otherwise the web viewer is served on loopback and its address printed; it stops with the
flight (`python -m analysis.view RUN --web` shows the whole recording afterwards).

The launcher runs `python -m sil.live` through `LiveView`; the process says `READY {json}`
(its UDP address and the viewer's URL) on stdout, flies until its standard input closes,
then says `DONE {json}` (its counts) and exits.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import selectors
import signal
import socket
import struct
import subprocess
import sys
import time
import urllib.request
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from aircraft import model as aircraft_model
from bridge import frames, mavlink_io
from sil import recording
from sil import scenario as scenario_mod

FILE = "live.rrd"  # in the run folder: what the live view drew
RCVBUF_BYTES = 1 << 21  # the bounded queue: about 4 s of a 40-vehicle realtime fleet's telemetry
DRAW_HZ = 10.0  # draws a wall-clock second at most: the stream's rate in realtime
TRAIL_S = 10.0  # the trails' length in simulated seconds
SLOT_LINE, LINK = (150, 150, 150), (60, 200, 90)  # the colours of a line to a slot and of a link
NICE = 10  # where SCHED_IDLE is refused: below the fleet's nodes all the same
READY_TIMEOUT_S = 60.0  # rerun's import and its server's start take seconds on 2 cores
SERVER_TIMEOUT_S = 30.0
_SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)
_ATTITUDE, _LOCAL = mavlink_io.mavlink2.MAVLINK_MSG_ID_ATTITUDE, mavlink_io.mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED
_STATUSTEXT = mavlink_io.mavlink2.MAVLINK_MSG_ID_STATUSTEXT


class LiveViewError(RuntimeError):
    """The live view could not start; the message says why."""


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rotate(q_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors v (N, 3) turned by unit quaternions q (N, 4: x, y, z, w), row by row."""
    u, w = q_xyzw[:, :3], q_xyzw[:, 3:4]
    c = np.cross(u, v)
    return v + 2.0 * w * c + 2.0 * np.cross(u, c)


class Fleet:
    """What the view knows of the fleet: each vehicle's recent positions (ENU, m) and attitudes
    (roll, pitch, yaw in rad, NED) by their times (s), from the telemetry heard; pure, so a
    test can feed it packets. `frame()` is the fleet at one time: the newest that every
    vehicle has reported (vehicles report at the same stamps, but a lockstep lane may run a
    batch ahead of another). In realtime (`stale_s`) it does not wait for a vehicle silent for
    over that much wall time (shown where it was last heard); in lockstep a vehicle that is
    slow is waited for, never drawn out of its time."""

    WIRES = {k: mavlink_io.WIRES[k] for k in (_LOCAL, _ATTITUDE, _STATUSTEXT)}
    HISTORY = 64  # samples kept a vehicle: 6.4 s at the stream's 10 Hz
    STALE_S = 1.0  # wall-clock seconds: realtime's

    def __init__(self, sc, stale_s: float | None = None):
        self.stale_s = stale_s
        self.formation = sc.formation_model
        self.n = sc.vehicles
        # each vehicle's samples, oldest first: [time_boot_ms, (e, n, u), (roll, pitch, yaw)]
        self.samples: list[deque] = [deque(maxlen=self.HISTORY) for _ in self._vs]
        self._euler = [(0.0, 0.0, 0.0)] * self.n  # the newest ATTITUDE, for the next position
        self.heard_at = np.full(self.n, -math.inf)  # wall time (s) of each vehicle's newest position
        self.notices: list[tuple[float, str]] = []
        rotors = [np.array([r.position_m for r in aircraft_model.load(sc.airframe(v)).rotors]) for v in self._vs]
        self.rotor_of = np.concatenate([np.full(len(r), i) for i, r in enumerate(rotors)])  # each rotor's vehicle index
        self.rotors_flu = np.concatenate(rotors)  # (R, 3) m, body FLU
        links = [(a - 1, b - 1) for a in self._vs for b in sc.heard_by(a)]
        self.links = np.array(links, dtype=int).reshape(-1, 2)

    @property
    def _vs(self) -> range:
        return range(1, self.n + 1)

    def take(self, mid: int, v: int, fields: tuple, wall_s: float = 0.0) -> bool:
        """One packet scanned from the stream (mavlink_io.scan): its message id, system id
        (the vehicle) and fields, heard at wall time `wall_s`; True when it changed what is drawn."""
        if not 1 <= v <= self.n:
            return False
        i, hist = v - 1, self.samples[v - 1]
        if mid == _LOCAL:
            ms, x, y, z = fields[:4]
            if hist and ms <= hist[-1][0]:
                return False  # a duplicate or a late one: the view goes forward
            hist.append([ms, frames.ned_to_enu((x, y, z)), self._euler[i]])
            self.heard_at[i] = wall_s
            return True
        if mid == _ATTITUDE:
            self._euler[i] = tuple(fields[1:4])
            if hist and hist[-1][0] == fields[0]:
                hist[-1][2] = self._euler[i]
            return True
        if mid == _STATUSTEXT:
            text = fields[1].split(b"\0", 1)[0].decode("utf-8", "replace")
            self.notices.append((hist[-1][0] / 1000.0 if hist else 0.0, f"V{v} {text}"))
            return True
        return False

    def frame(self, wall_s: float = 0.0) -> tuple[float, np.ndarray, np.ndarray] | None:
        """(t in s, positions (N, 3) with NaN rows for vehicles not shown, attitudes (N, 3))
        at wall time `wall_s`; None before any position."""
        newest = [h[-1][0] for h in self.samples if h]
        if not newest:
            return None
        awake = [
            h[-1][0]
            for i, h in enumerate(self.samples)
            if h and (self.stale_s is None or self.heard_at[i] >= wall_s - self.stale_s)
        ]
        ms = min(awake) if awake else max(newest)
        pos, euler = np.full((self.n, 3), np.nan), np.zeros((self.n, 3))
        for i, h in enumerate(self.samples):
            sample = next((s for s in reversed(h) if s[0] <= ms), None) if h else None
            if sample is not None:
                pos[i], euler[i] = sample[1], sample[2]
        return ms / 1000.0, pos, euler

    def slots(self, t: float) -> np.ndarray:
        leader = self.formation.leader(t)
        return np.array([self.formation.desired(v, t, leader) for v in self._vs])


class Drawer:
    """Draws the fleet's newest state into a Rerun recording stream, one call per kind."""

    def __init__(self, rr, rec, fleet: Fleet):
        self.rr, self.rec, self.fleet = rr, rec, fleet
        self.frames = 0  # drawn
        self.heard = 0  # fleet frames heard (the leader's positions)
        self._last_t = -math.inf
        self._labelled = False

    def static(self, duration_s: float) -> None:
        rr, rec, f = self.rr, self.rec, self.fleet
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        times = np.arange(0.0, duration_s + 1e-9, 0.1)
        lead = np.array([f.formation.leader(float(t)).r for t in times])
        rec.log("/world/leader_path", rr.LineStrips3D([lead], colors=[(150, 150, 150)], radii=0.01), static=True)
        colours = np.array([(230, 60, 50)] + [(60, 120, 230)] * (f.n - 1))
        rec.log("/world/vehicles", rr.Points3D.from_fields(radii=0.04, colors=colours), static=True)
        rec.log("/world/trails", rr.Points3D.from_fields(radii=0.01, colors=[(120, 120, 120)]), static=True)
        rec.log("/world/bodies", rr.LineStrips3D.from_fields(radii=0.01, colors=[(40, 40, 40)]), static=True)
        rec.log("/world/slots", rr.Points3D.from_fields(radii=0.03, colors=[(60, 200, 90)]), static=True)
        rec.log("/world/lines", rr.LineStrips3D.from_fields(radii=0.005), static=True)
        rec.log("/plots/errors_m", rr.SeriesLines(names=["I_a", "worst slot error"]), static=True)

    def draw(self, frames_heard: int) -> None:
        """The fleet at the newest time every vehicle has reported (Fleet.frame), if it is
        newer than the last drawn; `frames_heard` fleet frames arrived since the last draw
        (those not drawn are superseded). Vehicles not heard from yet are left out."""
        rr, rec, f = self.rr, self.rec, self.fleet
        self.heard += frames_heard
        frame = f.frame(time.monotonic())
        if frame is None or frame[0] <= self._last_t:
            return
        t, pos, euler = frame
        self._last_t = t
        self.frames += 1
        rec.set_time(recording.TIMELINE, duration=t)
        known = np.isfinite(pos[:, 0])
        everyone = bool(known.all())
        pos = np.where(known[:, None], pos, 0.0)
        if everyone and not self._labelled:  # the labels once, when all are there
            rec.log(
                "/world/vehicles", rr.Points3D.from_fields(labels=[f"V{v}" for v in range(1, f.n + 1)]), static=True
            )
            self._labelled = True
        rec.log("/world/vehicles", rr.Points3D.from_fields(positions=pos[known]))
        rec.log("/world/trails", rr.Points3D.from_fields(positions=pos[known]))
        q = recording.quaternions_xyzw(*np.degrees(euler.T))[f.rotor_of]
        centre = pos[f.rotor_of]
        arms = np.stack([centre, rotate(q, f.rotors_flu) + centre], axis=1)[known[f.rotor_of]]
        rec.log("/world/bodies", rr.LineStrips3D.from_fields(strips=arms))
        slots = f.slots(t)
        rec.log("/world/slots", rr.Points3D.from_fields(positions=slots[known]))
        # each vehicle's line to its slot (grey), then who hears whom (green), in one entity
        lines = np.stack([pos, slots], axis=1)[known]
        colours = [SLOT_LINE] * len(lines)
        if len(f.links):
            heard = known[f.links[:, 0]] & known[f.links[:, 1]]
            links = np.stack([pos[f.links[:, 0]], pos[f.links[:, 1]]], axis=1)[heard]
            lines = np.concatenate([lines, links])
            colours += [LINK] * len(links)
        rec.log("/world/lines", rr.LineStrips3D.from_fields(strips=lines, colors=colours))
        err = np.linalg.norm(slots - pos, axis=1)[known]
        if len(err):  # I_a once every vehicle is heard
            rec.log("/plots/errors_m", rr.Scalars([float(err.sum()) if everyone else math.nan, float(err.max())]))
        for t_n, text in f.notices:
            rec.set_time(recording.TIMELINE, duration=t_n)
            rec.log("/events", rr.TextLog(text))
        f.notices.clear()

    def blueprint(self, rrb):
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(
                    origin="/world",
                    name="formation (live)",
                    overrides={
                        "/world/trails": rrb.VisibleTimeRanges(
                            timeline=recording.TIMELINE,
                            start=rrb.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_S),
                            end=rrb.TimeRangeBoundary.cursor_relative(),
                        )
                    },
                ),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin="/plots", name="I_a and the worst slot error, m"),
                    rrb.TextLogView(origin="/events", name="events"),
                ),
                column_shares=[3, 2],
            )
        )


def _below_the_fleet() -> None:
    """This process (and every thread and child it starts from now on) runs only on CPU the
    fleet leaves idle: Linux's SCHED_IDLE; where that is refused, nice NICE."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        try:
            os.nice(NICE)
        except OSError:
            pass


def free_port() -> int:
    """A TCP port free on loopback now (for a server this process is about to start)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_http(url: str, proc: subprocess.Popen, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise LiveViewError(f"rerun's viewer server exited with code {proc.returncode}")
        try:
            with urllib.request.urlopen(url, timeout=1.0):
                return
        except OSError:
            time.sleep(0.2)
    raise LiveViewError(f"rerun's viewer server did not answer at {url} within {timeout_s:.0f} s")


def _serve(native: bool, web_port: int) -> tuple[subprocess.Popen, str, str]:
    """Rerun's viewer, on loopback: (its process, the SDK's address, what to tell the user)."""
    grpc = free_port()
    if native:  # the user's window: its own session, so it outlives the flight
        proc = subprocess.Popen(
            [*recording.rerun_cli(), "--bind", "127.0.0.1", "--port", str(grpc)],
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        time.sleep(1.0)
        return proc, f"rerun+http://127.0.0.1:{grpc}/proxy", "the native viewer"
    web = web_port or free_port()
    proc = subprocess.Popen(
        [
            *recording.rerun_cli(),
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--web-viewer-port",
            str(web),
            "--port",
            str(grpc),
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        # in this process's group (LiveView starts it in a group of its own): a signal to
        # the group stops both, whatever this process is doing when it comes
    )
    url = recording.web_url(web, grpc)
    _wait_http(f"http://127.0.0.1:{web}/", proc, SERVER_TIMEOUT_S)
    return proc, f"rerun+http://127.0.0.1:{grpc}/proxy", url


def stop_group(proc: subprocess.Popen) -> None:
    """Stops the process group `proc` leads: every process in it, even once the leader has
    exited (the group lives while any member does)."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            continue
        time.sleep(0.05)  # the leader is gone: give the rest of the group a moment
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break


def _stop_member(proc: subprocess.Popen) -> None:
    """Stops a child in this process's own group (its group is stopped by LiveView)."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _cpu_s(pid: int) -> float | None:
    """A process's CPU time so far (s, user and system), from /proc; None where there is none."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return round((int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK"), 3)


def _socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
    try:
        sock.setsockopt(socket.SOL_SOCKET, _SO_RXQ_OVFL, 1)  # the kernel counts what it drops
    except OSError:
        pass
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    return sock


def _drain(sock: socket.socket, fleet: Fleet, counts: dict) -> int:
    """Every datagram waiting; the number of fleet frames (leader positions) among them.
    counts["dropped"] is the kernel's count of datagrams it dropped for want of room, as of
    the newest datagram received (SO_RXQ_OVFL)."""
    leader_frames = 0
    while True:
        try:
            buf, anc, _, _ = sock.recvmsg(65536, socket.CMSG_SPACE(4))
        except BlockingIOError:
            return leader_frames
        counts["datagrams"] += bool(buf)  # the empty one is our own, sent to read the final count
        wall = time.monotonic()
        for level, kind, data in anc:
            if level == socket.SOL_SOCKET and kind == _SO_RXQ_OVFL and len(data) >= 4:
                counts["dropped"] = struct.unpack("I", data[:4])[0]  # the kernel's running count
        for mid, v, fields in mavlink_io.scan(buf, fleet.WIRES):
            counts["messages"] += 1
            if fleet.take(mid, v, fields, wall) and mid == _LOCAL and v == 1:
                leader_frames += 1


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sil.live", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", required=True, help="the flight's scenario.toml")
    p.add_argument("--web-port", type=int, default=0, help="the web viewer's HTTP port (0: any free port)")
    p.add_argument("--native", action="store_true", help="start the native viewer instead of serving the web one")
    p.add_argument("--save", default=None, help="also write what is drawn to this .rrd file")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="the fleet flies in realtime: a vehicle silent for 1 s is not waited for",
    )
    a = p.parse_args(argv)
    _below_the_fleet()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        rr, rrb = recording._rerun()
        sc = scenario_mod.load(Path(a.scenario))
        fleet = Fleet(sc, Fleet.STALE_S if a.realtime else None)
        server, sdk_url, where = _serve(a.native, a.web_port)
    except (recording.RecordingUnavailable, LiveViewError, scenario_mod.ScenarioError, OSError) as exc:
        print(f"ERROR {exc}", flush=True)
        return 2
    counts: dict[str, float] = {"datagrams": 0, "messages": 0, "dropped": 0}
    drawer = None
    cpu0 = time.process_time()  # the flight's share: not rerun's import and its server's start
    try:
        rec = rr.RecordingStream("formation_sil", recording_id=f"{sc.name}-{sc.seed}-live")
        drawer = Drawer(rr, rec, fleet)
        sinks = [rr.GrpcSink(sdk_url)] + ([rr.FileSink(a.save)] if a.save else [])
        rec.set_sinks(*sinks, default_blueprint=drawer.blueprint(rrb))
        drawer.static(sc.duration_s)
        sock = _socket()
        print("READY " + json.dumps({"udp": list(sock.getsockname()), "url": where}), flush=True)
        sel = selectors.DefaultSelector()
        stdin = sys.stdin.buffer
        sel.register(stdin, selectors.EVENT_READ)
        flying, period = True, 1.0 / DRAW_HZ
        next_draw = time.monotonic()
        while flying:
            # Woken DRAW_HZ times a second, not by each datagram: the socket holds what comes
            # between, and one pass reads it all (a few wake-ups cost less than hundreds).
            for key, _ in sel.select(max(0.0, next_draw - time.monotonic())):
                if key.fd == stdin.fileno() and not os.read(key.fd, 4096):
                    flying = False  # the launcher closed our input: the flight is over
            if time.monotonic() >= next_draw:
                drawer.draw(_drain(sock, fleet, counts))
                next_draw = max(next_draw + period, time.monotonic())
        # The kernel's drop count rides on the next datagram queued: one of our own carries
        # the drops after the fleet's last one.
        sock.sendto(b"", sock.getsockname())
        drawer.draw(_drain(sock, fleet, counts))
        rec.flush()
        rec.disconnect()
    finally:
        if drawer is not None:
            counts.update(frames=drawer.frames, superseded=max(0, drawer.heard - drawer.frames))
        counts["cpu_s"] = round(time.process_time() - cpu0, 3)
        if not a.native:
            counts["server_cpu_s"] = _cpu_s(server.pid) or 0.0
        print("DONE " + json.dumps(counts), flush=True)
        if not a.native:
            _stop_member(server)
    return 0


def summary(counts: dict) -> str:
    """The summary's line on the live view's counts."""
    if "error" in counts:
        return f"live view: {counts['error']}"
    d, n = counts.get("dropped", 0), counts.get("datagrams", 0)
    text = f"live view: drew {counts.get('frames', 0)} frames of the fleet from {n} datagrams"
    if counts.get("superseded"):
        text += f" ({counts['superseded']} frames superseded by newer ones before they were drawn)"
    if d:
        text += f"; DROPPED {d} datagrams: the viewer fell behind (the fleet did not wait)"
    return text


class LiveView:
    """The launcher's handle on the live view process (`python -m sil.live`)."""

    def __init__(
        self,
        scenario_toml: Path,
        web_port: int = 0,
        native: bool | None = None,
        log: Path | None = None,
        save: Path | None = None,
        realtime: bool = False,
    ):
        """Starts the process and waits for its READY (up to READY_TIMEOUT_S): `udp` is then
        the address the vehicles stream to, `url` where to watch. `save`: what is drawn goes
        to this .rrd file as well; `realtime`: the fleet flies paced (Fleet's stale rule);
        `log`: the process's messages; LiveViewError when it
        cannot start (the message says why)."""
        native = has_display() if native is None else native
        args = [sys.executable, "-m", "sil.live", "--scenario", str(scenario_toml), "--web-port", str(web_port)]
        if save is not None:
            args += ["--save", str(save)]
        if realtime:
            args.append("--realtime")
        if native:
            args.append("--native")
        self._log: Any = open(log, "wb") if log else subprocess.DEVNULL
        from sil.fleet import _die_with_parent

        self.proc = subprocess.Popen(
            args,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._log,
            preexec_fn=_die_with_parent,
            start_new_session=True,  # its viewer server is in its group: stopped with it
        )
        line = self._line(READY_TIMEOUT_S)
        if not line.startswith("READY "):
            self.close()
            raise LiveViewError(
                line[len("ERROR ") :] if line.startswith("ERROR ") else f"the live view did not start: {line!r}"
            )
        ready = json.loads(line[len("READY ") :])
        self.udp: tuple[str, int] = (ready["udp"][0], int(ready["udp"][1]))
        self.url: str = ready["url"]

    def _line(self, timeout_s: float) -> str:
        sel = selectors.DefaultSelector()
        assert self.proc.stdout is not None
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        if not sel.select(timeout_s):
            return f"no answer within {timeout_s:.0f} s"
        return self.proc.stdout.readline().decode(errors="replace").strip() or f"exited with code {self.proc.wait()}"

    def finish(self) -> dict:
        """Tell it the flight is over; its counts (datagrams, messages, dropped, frames, superseded)."""
        try:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            line = self._line(30.0)
            try:
                self.proc.wait(10)  # it stops its server itself
            except subprocess.TimeoutExpired:
                pass
        finally:
            self.close()
        return json.loads(line[len("DONE ") :]) if line.startswith("DONE ") else {"error": line}

    def close(self) -> None:
        """Stops the process (and its server) if it still runs; closes its pipes and log."""
        stop_group(self.proc)
        for f in (self.proc.stdin, self.proc.stdout):
            if f is not None and not f.closed:
                f.close()
        if self._log is not subprocess.DEVNULL and not self._log.closed:
            self._log.close()


if __name__ == "__main__":
    sys.exit(main())
