"""A pack: several vehicles, each with its sim node and its controller node, in one process.

    python -m bridge.launch --vehicles 60 --realtime --pack 10      # six packs of 10

Each vehicle in a pack keeps what it has alone: its JSBSim behind its own X-Plane socket
(any X-Plane client may still subscribe to it), its controller behind its own sockets and
MAVLink system id, its ground-station and API ports, its rows, tlog and reports. The sim
and the controller still talk X-Plane to each other, the same datagrams, but handed over in
memory (`Member.hand_over`: no system call between them; a sim link with faults keeps the
sockets), while every other X-Plane client talks to the sim's socket. In realtime the
leader link between pack-mates goes in memory too (`share_vehicle_links`). What a pack saves is
processes and system calls: one wake-up per period for K vehicles instead of 2K processes
woken in turn, and no context switch between a vehicle's sim and its controller.

Realtime (`fly_realtime`): one clock at the control rate for the pack. At each tick every
sim steps one period and sends its state, then every controller answers, then every sim
takes its throttles, so each vehicle's throttles are in place for its next step, as alone.
What other X-Plane clients send to a sim's or a controller's socket is read every
GCS_POLL_EVERY ticks (0.1 s), as the ground-station sockets are. A vehicle's tick is late
by when its FDM steps, and each vehicle's ticks are reported as a
sim node's are (TICKS lines, bridge/overrun.py). The launcher starts the packs' clocks a
fraction of a period apart (`phase_s`), so that packs sharing a CPU take turns.

Lockstep (`fly_lockstep`): batch by batch, as a lane flies (bridge/lanes.py); the flight is
the unpacked flight to the byte.

Launcher handshake (stdin/stdout, as a node's): `READY host` then, for each vehicle in
order, its sim, MAVLink and X-Plane-client ports; one `GO {json}` line back with
`vehicles` (by number: followers, gcs, api), `epoch_us`, `phase_s` and `view` (the live
view's address, or null); `STATUS {json}`
and `TICKS ticks missed late_ms vehicle` lines while flying; `DONE` at the end. Exit codes
as a controller node's: 0 flown, 2 bad arguments, 3 the flight failed (the message names
the vehicle).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from bridge import lanes, mavlink_io, netio, runtime
from controllers.cascade import LawFailure
from nodes import loops, simnode
from nodes.controller import ControllerNode
from nodes.fdm import FdmError
from nodes.signing import SigningError, load_key
from nodes.simlink import GIVE_UP_S, LinkTimeout
from nodes.simnode import SimNode
from nodes.stall import StallWatch
from sil import scenario as scenario_mod

_PR_SET_TIMERSLACK = 29  # <linux/prctl.h>


@dataclass
class Member:
    """One vehicle of a pack: its sim node and its controller node, each on its own sockets."""

    vehicle: int
    sim: SimNode
    ctrl: ControllerNode = None  # type: ignore[assignment]  # set in main() once its sim is up, before any loop
    hears_strangers: bool = True  # hears a vehicle of another pack: its MAVLink socket is read every tick

    def hand_over(self) -> None:
        """The sim and the controller hand each other their X-Plane datagrams in memory (the
        same bytes; every other X-Plane client still talks to the sim's socket)."""
        assert self.sim.owner is not None
        self.ctrl.simlink.local(self.sim, self.sim.owner)

    def answer(self, sockets: bool = True) -> None:
        """The controller answers the newest state its sim sent (realtime); `sockets` False:
        only what the sim and the pack-mates it hears handed over in memory is read, not the
        X-Plane socket, nor the MAVLink socket unless it hears a vehicle of another pack:
        there only strangers write."""
        s = None
        link = self.ctrl.simlink
        while True:  # the newest state wins, as in a controller alone
            nxt = link.recv(0.0) if sockets else link.recv_local()
            if nxt is None:
                break
            s = nxt
        if s is not None:
            # the pack's clock, not the answer, says when the flight ends
            loops.answer(self.ctrl, s, sockets or self.hears_strangers)


def parse_range(text: str) -> list[int]:
    """'A-B' (or 'A') as the vehicles A..B."""
    first, _, last = text.partition("-")
    try:
        a, b = int(first), int(last or first)
    except ValueError:
        raise ValueError(f"--vehicles must be A-B (vehicle numbers), got {text!r}") from None
    if not 1 <= a <= b:
        raise ValueError(f"--vehicles must be A-B with 1 <= A <= B, got {text!r}")
    return list(range(a, b + 1))


def _arguments(argv):
    p = argparse.ArgumentParser(prog="python -m sil.pack", description="Several vehicles in one process.")
    p.add_argument("--vehicles", required=True, help="the pack's vehicles, A-B")
    p.add_argument("--scenario", required=True, help="scenario TOML (the run folder's)")
    p.add_argument("--out", required=True, help="the run folder: rows, tlogs and reports of each vehicle")
    p.add_argument("--bind", default="127.0.0.1", help="address every socket binds (default loopback only)")
    p.add_argument("--realtime", action="store_true", help="fly on the pack's own clock (default: lockstep)")
    p.add_argument("--gcs", default="none", help="udpout:HOST:PORT of a ground station, or none")
    p.add_argument("--sign-key", default=None, help="MAVLink 2 signing key file")
    p.add_argument("--tick-load-ms", type=float, default=0.0, help="CPU burnt after each vehicle's tick, ms")
    p.add_argument("--no-tlog", action="store_true", help="write no vehicle<N>.tlog")
    return p.parse_args(argv)


def fly_realtime(
    members: list[Member],
    rate_hz: float,
    duration_s: float,
    *,
    phase_s: float = 0.0,
    load_s: float = 0.0,
    report_ticks=None,
    emit=None,
) -> None:
    """The whole realtime flight of a pack: at each tick, phase_s after the fleet's, the
    members in turn. A member's tick is late by when its FDM steps, its pack-mates' work
    before it included. report_ticks(lines) gets the tick reports that came due, one
    "ticks missed late_ms vehicle" string each; emit(), after every tick, writes what the
    members had to tell the launcher (their STATUS lines), in one write.

    The members share the tick instead of each having a slot of its own in the period:
    measured with 60 vehicles in packs of 30, slots missed 6.0 % of the ticks against 1.5 %
    (every member then starts with caches that the other packs have just used). And the
    tick goes stage by stage over the members (every sim steps, then every controller
    answers, then every sim takes its throttles), so each stage's code stays in the caches
    from one member to the next."""
    share_vehicle_links(members)
    for m in members:
        m.ctrl.cpu0 = time.process_time()
        m.hand_over()
        m.ctrl.simlink.subscribe()
    for m in members:
        m.sim.drain()  # the subscription: each sim sends its state of frame 0 at once
        m.answer()  # and frame 0's throttles come back before the first tick, as alone
        m.sim.drain()
    period = 1.0 / rate_hz
    last = int(round(duration_s * rate_hz))
    lead = members[0].sim
    due: list[str] = []
    reporters = (
        {
            m.vehicle: (lambda v: lambda n, missed, late: due.append(f"{n} {missed} {late:.3f} {v}"))(m.vehicle)
            for m in members
        }
        if report_ticks
        else {}
    )
    deadline = time.monotonic() + phase_s + period
    ticks = 0
    while lead.k < last:
        now = time.monotonic()
        if deadline > now:
            time.sleep(deadline - now)
            continue
        # the sockets, where only other X-Plane clients write, are read every few ticks:
        # two empty reads a vehicle and tick saved
        sockets = ticks % loops.GCS_POLL_EVERY == 0
        ticks += 1
        for m in members:
            m.sim.tick(deadline, time.monotonic(), reporters.get(m.vehicle), load_s)
        for m in members:
            m.answer(sockets)
        for m in members:
            # the throttles just sent (and what other clients sent), in place for the next tick
            m.sim.drain(sockets=sockets)
        if due:
            report_ticks(due)
            due.clear()
        if emit is not None:
            emit()
        deadline = lead.next_deadline(deadline, now)
    for m in members:
        m.sim.stepping = False  # the flight is over: what still comes is counted, nothing moves
        m.sim.drain()
    listening = [m for m in members if m.ctrl.inp.hears]
    end = time.monotonic() + loops.END_GRACE_S
    while listening and time.monotonic() < end:  # the last samples of other packs may be on their way
        for m in listening:
            m.ctrl.inp.read_inbox()  # a pack-mate that answered after this vehicle in the last tick
            m.ctrl.inp.drain(0.0)
        time.sleep(0.005)


def share_vehicle_links(members: list[Member]) -> None:
    """Realtime: each member's LOCAL_POSITION_NED datagrams to the pack-mates that hear it are
    handed over in memory (the same bytes, stamped at the hand-over), not sent: a system
    call saved on each end of each such link every period. The pack-mates are known by the
    addresses of their MAVLink sockets, as the launcher named them; a member that hears a
    vehicle whose datagrams still come by socket (of another pack) reads it every tick."""
    by_addr = {tuple(m.ctrl.inp.sock.getsockname()[:2]): m for m in members}
    inboxes = {a: x.ctrl.inp.inbox for a, x in by_addr.items()}
    in_memory: dict[int, set[int]] = {m.vehicle: set() for m in members}  # member -> who hands it over
    for m in members:
        m.ctrl.out.local(inboxes)
        for a in m.ctrl.out.followers:
            if a in by_addr:
                in_memory[by_addr[a].vehicle].add(m.vehicle)
    for m in members:
        m.hears_strangers = any(j not in in_memory[m.vehicle] for j in m.ctrl.inp.hears)


def fly_lockstep(
    members: list[Member],
    last: int,
    *,
    batch: int = lanes.BATCH,
    reports: lanes.BatchReports | None = None,
    pack_id: int = 1,
    other_packs: tuple[int, ...] = (),
    emit=None,
) -> None:
    """The whole lockstep flight of a pack, batch by batch: each member flies `batch` frames
    (its controller answers frame k, its sim steps to k + 1), then sends the batch's samples
    to those who hear it, in one datagram; then the next member. A vehicle hears only
    vehicles upstream of it (no mesh, as in lanes), so what a member needs is already here
    or comes from an earlier pack. The leader's pack starts batch n only once every other
    pack reported batch n - AHEAD + 1 flown (bridge/lanes.py's rule), so no socket queues
    more than a few batches. emit(), after every batch, writes what the members had to tell
    the launcher (their STATUS lines) in one write: a wake-up of the launcher a batch, not
    one a vehicle every STATUS_EVERY frames. The flight is the same to the last bit as
    unpacked."""
    for m in members:
        m.ctrl.cpu0 = time.process_time()
        m.hand_over()
        m.ctrl.simlink.serve = m.sim.drain  # a lost frame or state is asked for again, and served here
        m.ctrl.inp.bufsize = max(m.ctrl.inp.bufsize, batch * mavlink_io.LPN_PACKET_MAX)
        m.ctrl.simlink.subscribe()
        m.sim.drain()  # the subscription: the state of frame 0 is on its way to the controller
    leads = members[0].vehicle == 1 and reports is not None
    for n, start in enumerate(range(0, last + 1, batch)):
        end = min(last, start + batch - 1)
        if leads and reports is not None:
            reports.wait(list(other_packs), n - lanes.AHEAD + 1)
        for m in members:
            node = m.ctrl
            for k in range(start, end + 1):
                loops.lockstep_period(node, k, last, False)
                if k < last:
                    m.sim.drain(until_step=True)  # frame k's throttles: the sim steps to k + 1 and sends that state
            m.sim.drain()  # what other X-Plane clients sent to the sim's socket meanwhile
            if node.out.followers:
                node.out.publish()
        if emit is not None:
            emit()
        if reports is not None and not leads:
            reports.report(pack_id, n)
    for m in members:
        m.ctrl.inp.finish(last)


def _fine_timers() -> None:
    """Ask Linux for 1 us of timer slack instead of 50 us: a realtime pack sleeps to each tick."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_TIMERSLACK, 1000)
    except OSError:
        pass


def main(argv: list[str] | None = None) -> int:
    a = _arguments(argv)
    tag = "[pack]"
    socks = []
    try:
        vehicles = parse_range(a.vehicles)
        tag = f"[pack{vehicles[0]}-{vehicles[-1]}]"
        sc = scenario_mod.load(a.scenario)
        if not a.realtime and sc.topology == "mesh":
            raise ValueError("a lockstep pack needs every vehicle to hear only vehicles before it: not a mesh")
        if vehicles[-1] > sc.vehicles:
            raise ValueError(f"--vehicles {a.vehicles}: the scenario has {sc.vehicles} vehicles")
        gcs_addr = netio.parse_gcs(a.gcs)
        key = load_key(a.sign_key) if a.sign_key else None
        members, ports = [], []
        for i in vehicles:
            sim_sock, xp_sock = netio.udp_socket(a.bind, 0), netio.udp_socket(a.bind, 0)
            mav_sock = netio.udp_socket(a.bind, 0, kernel_timestamps=True)
            socks += [sim_sock, xp_sock, mav_sock]
            sim_args = simnode.parser().parse_args(
                simnode.scenario_args(sc, i, bind=a.bind, realtime=a.realtime, tick_load_ms=a.tick_load_ms)
            )
            sim = simnode.build(
                sim_args, sim_sock, log=(lambda v: lambda msg: print(f"[sim{v}] {msg}", file=sys.stderr, flush=True))(i)
            )
            sim.owner = xp_sock.getsockname()  # only this vehicle's controller commands its throttles
            members.append(Member(i, sim))
            ports += [sim_sock.getsockname()[1], mav_sock.getsockname()[1], xp_sock.getsockname()[1]]
    except (ValueError, FdmError, scenario_mod.ScenarioError, netio.EndpointError, SigningError) as exc:
        print(f"{tag} error: {exc}", file=sys.stderr)
        for s in socks:
            s.close()
        return 2
    print(f"READY {a.bind} " + " ".join(str(p) for p in ports), flush=True)
    line = sys.stdin.readline()
    if not line.startswith("GO "):
        print(f"{tag} error: expected a GO line on stdin, got {line[:40]!r}", file=sys.stderr)
        for s in socks:
            s.close()
        return 2
    go = json.loads(line[3:])
    out = Path(a.out)

    pending: list[str] = []  # lines for the launcher, written together once a batch or tick

    def status(d):
        pending.append("STATUS " + json.dumps(d) + "\n")

    def emit():  # one write of whole lines, as the StallWatch thread's lines are
        if pending:
            sys.stdout.write("".join(pending))
            sys.stdout.flush()
            pending.clear()

    def report_ticks(lines):
        pending.extend(f"TICKS {x}\n" for x in lines)
        emit()

    runtime.stop_on_signals()
    interrupted, error, rc = False, None, 0
    watch = None
    cpu0 = time.process_time()
    try:
        for n, m in enumerate(members):
            peers = go["vehicles"][str(m.vehicle)]
            gcs_sock = netio.udp_socket(a.bind, 0) if gcs_addr else None
            api_sock = netio.udp_socket(a.bind, 0) if peers.get("api") else None
            view_sock = netio.udp_socket(a.bind, 0) if go.get("view") else None
            socks += [s for s in (gcs_sock, api_sock, view_sock) if s is not None]
            xp_sock, mav_sock = socks[3 * n + 1], socks[3 * n + 2]
            m.ctrl = ControllerNode(
                m.vehicle,
                sc,
                xp_sock=xp_sock,
                mav_sock=mav_sock,
                sim_addr=m.sim.sock.getsockname(),
                followers=[tuple(f) for f in peers["followers"]],
                gcs_sock=gcs_sock,
                gcs_addr=gcs_addr,
                api_sock=api_sock,
                api_addr=tuple(peers["api"]) if peers.get("api") else None,
                view_sock=view_sock,
                view_addr=tuple(go["view"]) if go.get("view") else None,
                out_dir=out,
                lockstep=not a.realtime,
                epoch_us=int(go["epoch_us"]),
                status=status,
                sign_key=key,
                tlog=not a.no_tlog,
            )
        runtime.start_flight()
        watch = StallWatch([m.ctrl for m in members]).start()
        if a.realtime:
            _fine_timers()
            fly_realtime(
                members,
                sc.control_rate_hz,
                sc.duration_s,
                phase_s=float(go.get("phase_s", 0.0)),
                load_s=a.tick_load_ms / 1e3,
                report_ticks=report_ticks,
                emit=emit,
            )
        else:
            reports = go.get("reports")
            fly_lockstep(
                members,
                sc.periods,
                pack_id=members[0].vehicle,
                other_packs=tuple(go.get("packs", ())),
                emit=emit,
                reports=None
                if reports is None
                else lanes.BatchReports(int(reports), timeout_s=GIVE_UP_S * (len(go.get("packs", ())) + 1), who=tag),
            )
    except runtime.Stop:
        interrupted = True
    except (LinkTimeout, LawFailure, FdmError, ValueError, lanes.LaneError) as exc:
        error, rc = str(exc), 3
        print(f"{tag} error: {exc}", file=sys.stderr, flush=True)
    finally:
        runtime.ignore_signals()
        if watch is not None:
            watch.stop()
        runtime.end_flight()
        _write_reports(members, out, interrupted, error, time.process_time() - cpu0)
        for s in socks:
            s.close()
    if rc == 0 and not interrupted:
        print("DONE", flush=True)
    return rc


def _write_reports(members: list[Member], out: Path, interrupted: bool, error: str | None, cpu_s: float) -> None:
    """Each vehicle's sim{i}.json and vehicle{i}.json, as its nodes alone write them. The
    pack's CPU time is one process's: each of its 2K nodes is given an equal share, and the
    `pack` entry says so."""
    share = cpu_s / (2 * len(members)) if members else 0.0
    pack = {
        "vehicles": [m.vehicle for m in members],
        "cpu_s": cpu_s,
        "pid": os.getpid(),
        "cpu_s_is": "the pack's CPU time shared equally among its nodes",
    }
    for m in members:
        rep = m.sim.report()
        rep.update(cpu_s=share, pack=pack)
        (out / f"sim{m.vehicle}.json").write_text(json.dumps(rep) + "\n")
        if m.ctrl is not None:
            m.ctrl.close()
            rep = m.ctrl.report(interrupted, error)
            rep.update(cpu_s=share, pack=pack)
            (out / f"vehicle{m.vehicle}.json").write_text(json.dumps(rep) + "\n")


if __name__ == "__main__":
    sys.exit(main())
