"""How a flight is flown: one options object, from the command line, the Python front door
or a study, to the launcher and every process it starts.

What is flown (the fleet, the law, the wind, the links' faults) is the scenario's; these
options change only how: paced or lockstep, which ports, which files, how many processes.
`FlightOptions.check()` refuses a bad combination with the option's command-line name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

from controllers.scenario import ScenarioError

ON_OVERRUN = ("warn", "stop")
DEFAULT_REALTIME_GCS = "udpout:127.0.0.1:14550"  # QGroundControl's and MAVProxy's listening port
DEFAULT_API_PORT_BASE = 14540  # vehicle i's API port is 14540 + i - 1, PX4 SITL's numbering


@dataclass(frozen=True)
class FlightOptions:
    """How a flight is flown. FIELD_DOCS says what each field does (the command line's
    meaning: docs/reference.md)."""

    realtime: bool = False
    gcs: str | None = None
    api_port_base: int | None = None
    sign_key: str | Path | None = None
    bind: str = "127.0.0.1"
    fleet_file: str | Path | None = None
    use_lanes: bool = True
    on_overrun: str = "warn"
    tick_load_ms: float = 0.0
    warm_start: bool = False
    pack: int | None = 0
    tlog: bool = True
    rrd: bool = True
    view: bool = False
    view_port: int = 9090
    trajectory: bool = True
    plots: bool = True
    quiet: bool = True

    def check(self) -> FlightOptions:
        """self, or ScenarioError naming the option (as the command line spells it) that is wrong."""
        if self.plots and not self.trajectory:
            raise ValueError("plots are drawn from trajectory.csv: trajectory=False needs plots=False")
        if self.on_overrun not in ON_OVERRUN:
            raise ScenarioError(f"--on-overrun must be {' or '.join(ON_OVERRUN)}, got {self.on_overrun!r}")
        if not (math.isfinite(self.tick_load_ms) and self.tick_load_ms >= 0):
            raise ScenarioError(f"--tick-load-ms must be a time >= 0 ms, got {self.tick_load_ms}")
        if not self.realtime and (self.tick_load_ms or self.on_overrun != "warn"):
            raise ScenarioError(
                "--tick-load-ms and --on-overrun are for realtime flights (--realtime): "
                "a lockstep flight waits for every node and cannot fall behind"
            )
        if self.pack is not None and (not isinstance(self.pack, int) or isinstance(self.pack, bool) or self.pack < 0):
            raise ScenarioError(
                f"--pack must be a number of vehicles per process >= 1 (0: a process pair per vehicle), "
                f"got {self.pack!r}"
            )
        if self.view and self.fleet_file:
            raise ScenarioError("--view listens on this host's loopback: it cannot be combined with --fleet")
        if not isinstance(self.view_port, int) or not (self.view_port == 0 or 1024 <= self.view_port <= 65535):
            raise ScenarioError(
                f"--view-port must be 0 (any free port) or a port in [1024, 65535], got {self.view_port!r}"
            )
        if self.pack and self.fleet_file:
            raise ScenarioError("--pack puts vehicles in processes on this host: it cannot be combined with --fleet")
        return self

    @property
    def gcs_endpoint(self) -> str:
        """The ground station's endpoint, its default filled in."""
        return self.gcs if self.gcs is not None else (DEFAULT_REALTIME_GCS if self.realtime else "none")

    @property
    def api_base(self) -> int:
        """Vehicle 1's API port (0: none), its default filled in."""
        if self.api_port_base is not None:
            return self.api_port_base
        return DEFAULT_API_PORT_BASE if self.realtime else 0


NAMES = tuple(f.name for f in fields(FlightOptions))
# What each field does, the one place it is written (formation_sil.OPTIONS is made from it).
FIELD_DOCS: dict[str, str] = {
    "realtime": "paced to the wall clock at the control rate; False: lockstep",
    "gcs": 'udpout:HOST:PORT or "none"; None: DEFAULT_REALTIME_GCS in realtime, none in lockstep',
    "api_port_base": "vehicle i's MAVLink port is N + i - 1; 0: none; None: 14540 in realtime",
    "sign_key": "MAVLink 2 signing: a 32-byte key file or a passphrase file",
    "bind": "the address the nodes bind",
    "fleet_file": "a host (address, command) per vehicle",
    "use_lanes": "lockstep: each vehicle gets its CPU for a batch of periods",
    "on_overrun": "realtime: warn, or stop the flight when the host falls behind for good",
    "tick_load_ms": "realtime: CPU burnt in each sim node after each tick, ms",
    "warm_start": "fork the nodes from a warm fork server of this run's own",
    "pack": "K vehicles per process; 0: a process pair each; None: the launcher's rule",
    "tlog": "write flight.tlog and each vehicle's own",
    "rrd": "write flight.rrd, the flight as a Rerun recording (needs the view extra: rerun-sdk)",
    "view": "stream the flight to Rerun's viewer as it flies: native with a display, else the web viewer (sil/live.py)",
    "view_port": "the live web viewer's HTTP port on loopback; 0: any free port",
    "trajectory": "write trajectory.csv (the metrics are the same without)",
    "plots": "draw the run folder's figures",
    "quiet": "print no progress",
}
