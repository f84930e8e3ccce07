"""The processes of one flight and their handshake: who starts with which arguments, and the
GO line that wires each to its peers once all have said READY.

Two shapes of fleet:
- `start_nodes`: the paper's, a sim node and a controller node per vehicle (2N processes),
  in lanes when the launcher gives a lane plan (bridge/lanes.py);
- `start_packs`: `--pack K`, K vehicles per process (sil/pack.py).
Both return the processes whose exit ends the flight, once the GO lines are sent.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

from bridge import netio
from controllers.scenario import Scenario
from nodes import simnode
from sil.fleet import Fleet, Node
from sil.options import FlightOptions


@dataclass(frozen=True)
class Wiring:
    """What every process of a flight is told: the scenario, the run folder, how to fly."""

    sc: Scenario
    out: Path  # the run folder
    opts: FlightOptions
    view: tuple[str, int] | None = None  # the live view's UDP address (sil/live.py), or None

    @property
    def realtime(self) -> bool:
        return self.opts.realtime

    @property
    def gcs_endpoint(self) -> str:  # "udpout:HOST:PORT" or "none"
        return self.opts.gcs_endpoint

    @property
    def gcs_addr(self):
        return netio.parse_gcs(self.gcs_endpoint)

    def api(self, vehicle: int):
        """Vehicle i's API endpoint [host, port] (on the ground station's host), or None."""
        base = self.opts.api_base
        if not base:
            return None
        gcs = self.gcs_addr
        return [gcs[0] if gcs else "127.0.0.1", base + vehicle - 1]


@dataclass
class Started:
    ctrls: list[Node]  # the processes whose exit ends the flight
    vehicle_of: dict[int, int]  # id(a sim node's Node) -> its vehicle, for tick reports
    go_at: float  # time.monotonic() when the GO lines went out


def start_nodes(fleet: Fleet, w: Wiring, hosts, lane_plan=None) -> Started:
    """A sim node and a controller node per vehicle, on hosts (sil/fleetfile.py)."""
    sc, out = w.sc, w.out
    sims, ctrls, vehicle_of = [], [], {}
    for i, host in enumerate(hosts, start=1):
        bind, wrapper = host.address, list(host.command)
        local = netio.is_loopback(bind)  # network-facing nodes keep their ASLR
        args = ["--announce", "--await-go"] + simnode.scenario_args(
            sc, i, bind=bind, realtime=w.realtime, tick_load_ms=w.opts.tick_load_ms, report=out / f"sim{i}.json"
        )
        cpu = lane_plan.cpu_of(i) if lane_plan else None
        sims.append(
            fleet.start(f"sim {i}", "nodes.simnode", args, wrapper, same_layout=local, batch=not w.realtime, cpu=cpu)
        )
        vehicle_of[id(sims[-1])] = i
        args = [
            "--vehicle",
            str(i),
            "--scenario",
            str(out / "scenario.toml"),
            "--out",
            str(out),
            "--bind",
            bind,
            "--announce",
            "--gcs",
            w.gcs_endpoint,
        ]
        if w.realtime:
            args.append("--realtime")
        if w.opts.sign_key:
            args += ["--sign-key", str(w.opts.sign_key)]
        if not w.opts.tlog:
            args.append("--no-tlog")
        ctrls.append(
            fleet.start(
                f"controller {i}",
                "nodes.node",
                args,
                wrapper,
                same_layout=local,
                batch=not w.realtime,
                cpu=cpu,
                pass_fds=lane_plan.fds_of(i) if lane_plan else (),
            )
        )
    if lane_plan:
        lane_go = [lane_plan.go(i) for i in range(1, sc.vehicles + 1)]
        lane_plan.close()  # every controller has its own copies now
    fleet.wait_ready(sims + ctrls)  # all 2N start together: their imports overlap
    epoch_us = int(time.time() * 1e6)
    mav = {i: list(c.at) for i, c in enumerate(ctrls, start=1)}
    go_at = time.monotonic()
    for sim, c in zip(sims, ctrls, strict=True):
        fleet.send_line(sim, "GO " + json.dumps({"owner": [c.at[0], c.ports[1]]}))
    gcs_addr = w.gcs_addr
    for i, (sim, c) in enumerate(zip(sims, ctrls, strict=True), start=1):
        go = {
            "sim": list(sim.at),
            "followers": [mav[j] for j in sc.heard_by(i)],
            "gcs": list(gcs_addr) if gcs_addr else None,
            "epoch_us": epoch_us,
            "api": w.api(i),
            "view": list(w.view) if w.view else None,
            "lane": lane_go[i - 1] if lane_plan else None,
        }
        fleet.send_line(c, "GO " + json.dumps(go))
    return Started(ctrls, vehicle_of, go_at)


def pack_groups(vehicles: int, pack: int) -> list[list[int]]:
    """Vehicles 1..N in packs of `pack`, in order (the last may be smaller)."""
    if pack < 1:
        raise ValueError(f"a pack holds at least one vehicle, got {pack}")
    return [list(range(a, min(a + pack, vehicles + 1))) for a in range(1, vehicles + 1, pack)]


def start_packs(fleet: Fleet, w: Wiring, pack: int, bind: str) -> Started:
    """Vehicles in packs of `pack` (sil/pack.py), all on `bind`. Pack p of P starts its
    clock p/P of a period after the first, so packs that share a CPU take turns."""
    sc, out = w.sc, w.out
    groups = pack_groups(sc.vehicles, pack)
    # lockstep: the other packs report their batches to the leader's (sil/pack.py)
    reports = os.pipe() if not w.realtime and len(groups) > 1 else None
    nodes = []
    for p, g in enumerate(groups):
        args = [
            "--vehicles",
            f"{g[0]}-{g[-1]}",
            "--scenario",
            str(out / "scenario.toml"),
            "--out",
            str(out),
            "--bind",
            bind,
            "--gcs",
            w.gcs_endpoint,
            f"--tick-load-ms={w.opts.tick_load_ms!r}",
        ]
        if w.realtime:
            args.append("--realtime")
        if w.opts.sign_key:
            args += ["--sign-key", str(w.opts.sign_key)]
        if not w.opts.tlog:
            args.append("--no-tlog")
        fds = () if reports is None else (reports[0] if p == 0 else reports[1],)
        nodes.append(
            fleet.start(f"pack {g[0]}-{g[-1]}", "sil.pack", args, same_layout=True, batch=not w.realtime, pass_fds=fds)
        )
    if reports is not None:
        for fd in reports:  # every pack has its own copy: a pack that dies shows as an end of file
            os.close(fd)
    fleet.wait_ready(nodes)
    mav = {}
    for node, g in zip(nodes, groups, strict=True):
        for n, v in enumerate(g):
            mav[v] = [node.at[0], node.ports[3 * n + 1]]
    epoch_us = int(time.time() * 1e6)
    go_at = time.monotonic()
    period = 1.0 / sc.control_rate_hz
    for p, (node, g) in enumerate(zip(nodes, groups, strict=True)):
        go = {
            "epoch_us": epoch_us,
            "phase_s": p * period / len(groups),
            "view": list(w.view) if w.view else None,
            "vehicles": {str(v): {"followers": [mav[j] for j in sc.heard_by(v)], "api": w.api(v)} for v in g},
        }
        if reports is not None:
            go["reports"] = reports[0] if p == 0 else reports[1]
            if p == 0:
                go["packs"] = [h[0] for h in groups[1:]]
        fleet.send_line(node, "GO " + json.dumps(go))
    return Started(nodes, {}, go_at)
