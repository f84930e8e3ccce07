"""Start-up of a controller node: the command line, the launcher's handshake, signals, the report.

Started by the launcher (`--announce`) a node prints `READY host mavlink-port xplane-port`,
reads one `GO {json}` line on stdin with its peers (its sim node; for the leader, the
followers; the ground station; the lockstep epoch; its lane), prints `STATUS {json}` lines
while it flies (and `STALL {json}` when its own period stops returning:
nodes/stall.py) and `DONE` at the end. Exit codes: 0 flown, 2 bad arguments, 3 the flight
failed (a silent peer, a lane error, or a law that failed: the message names it).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from bridge import lanes, netio, runtime, shipped, tomlfile
from controllers import scenario as scenario_mod
from controllers.cascade import LawFailure
from nodes import loops
from nodes.controller import ControllerNode
from nodes.signing import SigningError, load_key
from nodes.simlink import GIVE_UP_S, LinkTimeout
from nodes.stall import StallWatch


def _arguments(argv):
    p = argparse.ArgumentParser(prog="python -m nodes.node", description="One vehicle's controller node.")
    p.add_argument("--vehicle", type=int, required=True, help="vehicle number = MAVLink system id (1 leads)")
    p.add_argument("--sim", default=None, help="the sim node, HOST:PORT (the launcher sends it in GO)")
    p.add_argument(
        "--scenario",
        default=str(shipped.DEFAULT_SCENARIO),
        help="scenario TOML: the run folder's, resolved by the launcher (default: the paper's triangle)",
    )
    p.add_argument("--out", default=None, help="folder for vehicle<N>.rows / .tlog / .json")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default loopback only)")
    p.add_argument("--realtime", action="store_true", help="follow the sim's clock instead of lockstep")
    p.add_argument("--gcs", default="none", help="udpout:HOST:PORT of a ground station, or none")
    p.add_argument(
        "--api", default="none", help="udpout:HOST:PORT of this vehicle's API port (MAVSDK, pymavlink scripts), or none"
    )
    p.add_argument("--followers", default="", help="comma-separated follower HOST:PORT (leader)")
    p.add_argument("--announce", action="store_true", help="print READY, then read GO {json} on stdin")
    p.add_argument("--sign-key", default=None, help="MAVLink 2 signing: a 32-byte key file, or a passphrase file")
    p.add_argument("--no-tlog", action="store_true", help="write no vehicle<N>.tlog")
    return p.parse_args(argv)


def _handshake(a, tag: str, mav_sock, xp_sock, peers: dict) -> str | None:
    """READY out, GO in: fills peers; an error message, or None."""
    host, port = mav_sock.getsockname()
    print(f"READY {host} {port} {xp_sock.getsockname()[1]}", flush=True)
    line = sys.stdin.readline()
    if not line.startswith("GO "):
        return f"{tag} error: expected a GO line on stdin, got {line[:40]!r}"
    go = json.loads(line[3:])
    peers.update({k: go[k] for k in ("followers", "gcs", "api", "view", "epoch_us", "lane") if k in go})
    if go.get("sim"):
        peers["sim"] = tuple(go["sim"])
    if peers["lane"]:
        try:
            peers["lane"] = lanes.Member.from_go(a.vehicle, peers["lane"], GIVE_UP_S)
        except (KeyError, TypeError, ValueError) as exc:
            return f"{tag} error: the GO line's lane entry is malformed ({exc!r})"
    return None


def main(argv: list[str] | None = None) -> int:
    a = _arguments(argv)
    tag = f"[ctrl{a.vehicle}]"
    try:
        sc = scenario_mod.from_dict(
            tomlfile.read(a.scenario, "scenario file", scenario_mod.ScenarioError), source=a.scenario
        )
        if a.sim is None and not a.announce:
            raise netio.EndpointError("--sim HOST:PORT is needed when no launcher sends it")
        gcs_addr = netio.parse_gcs(a.gcs)
        xp_sock = netio.udp_socket(a.bind, 0)
        mav_sock = netio.udp_socket(a.bind, 0, kernel_timestamps=True)
        key = load_key(a.sign_key) if a.sign_key else None
        peers: dict[str, Any] = {
            "followers": [netio.parse_hostport(f, "--followers") for f in a.followers.split(",") if f],
            "gcs": gcs_addr,
            "api": netio.parse_gcs(a.api),
            "view": None,
            "epoch_us": int(time.time() * 1e6),
            "lane": None,
            "sim": netio.parse_hostport(a.sim, "--sim") if a.sim else None,
        }
    except (scenario_mod.ScenarioError, netio.EndpointError, SigningError) as exc:
        print(f"{tag} error: {exc}", file=sys.stderr)
        return 2
    if a.announce:
        problem = _handshake(a, tag, mav_sock, xp_sock, peers)
        if problem:
            print(problem, file=sys.stderr)
            return 2
    gcs_sock = netio.udp_socket(a.bind, 0) if peers["gcs"] else None
    api_sock = netio.udp_socket(a.bind, 0) if peers["api"] else None
    view_sock = netio.udp_socket(a.bind, 0) if peers["view"] else None

    def status(d):  # one write of the whole line, as the StallWatch thread's lines are
        sys.stdout.write("STATUS " + json.dumps(d) + "\n")
        sys.stdout.flush()

    runtime.stop_on_signals()
    node = watch = None
    interrupted, error, rc = False, None, 0
    try:
        node = ControllerNode(
            a.vehicle,
            sc,
            xp_sock=xp_sock,
            mav_sock=mav_sock,
            sim_addr=tuple(peers["sim"]),
            followers=[tuple(f) for f in peers["followers"]],
            gcs_sock=gcs_sock,
            gcs_addr=tuple(peers["gcs"]) if peers["gcs"] else None,
            api_sock=api_sock,
            api_addr=tuple(peers["api"]) if peers["api"] else None,
            view_sock=view_sock,
            view_addr=tuple(peers["view"]) if peers["view"] else None,
            out_dir=Path(a.out) if a.out else None,
            lockstep=not a.realtime,
            epoch_us=int(peers["epoch_us"]),
            status=status,
            sign_key=key,
            tlog=not a.no_tlog,
        )
        runtime.start_flight()
        watch = StallWatch([node]).start()
        if a.realtime:
            loops.fly_realtime(node)
        else:
            loops.fly_lockstep(node, peers["lane"])
    except runtime.Stop:
        interrupted = True
    except (LinkTimeout, lanes.LaneError, LawFailure) as exc:
        error, rc = str(exc), 3
        print(f"{tag} error: {exc}", file=sys.stderr, flush=True)
    finally:
        runtime.ignore_signals()
        if watch is not None:
            watch.stop()
        runtime.end_flight()
        if node is not None:
            node.close()
            if a.out:
                (Path(a.out) / f"vehicle{a.vehicle}.json").write_text(
                    json.dumps(node.report(interrupted, error)) + "\n"
                )
        for s in (xp_sock, mav_sock, gcs_sock, api_sock, view_sock):
            if s is not None:
                s.close()
    if rc == 0 and not interrupted:
        print("DONE", flush=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
