"""Watch a run folder's flight in Rerun's viewer, scrubbing simulated time.

    python -m analysis.view RUN_DIR                 # the native viewer, where there is a display
    python -m analysis.view RUN_DIR --web [--web-port 9090] [--grpc-port 9876]

A run folder without flight.rrd (flown with --no-rrd, or before the recording existed) is
converted first from its trajectory.csv, scenario.toml and metrics.json (sil/recording.py).
With --web (the default without a display) the viewer is served on loopback only and its
address printed; it serves until stopped (Ctrl-C, or a signal), and stops its server.
Needs the view extra: `pip install "formation-sil[view]"` (rerun-sdk).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from sil import recording
from sil import scenario as scenario_mod


class ViewError(RuntimeError):
    """The run folder cannot be shown; the message says why."""


def recording_of(run: Path) -> Path:
    """RUN/flight.rrd, written from the run folder's files when it is not there."""
    run = Path(run)
    path = run / recording.FILE
    if path.is_file():
        return path
    for name in ("trajectory.csv", "scenario.toml"):
        if not (run / name).is_file():
            raise ViewError(f"{run} is not a run folder: it has no {name}")
    sc = scenario_mod.load(run / "scenario.toml")
    m = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").is_file() else {}
    return recording.write(run, sc, m)


def serve_web(rrd: Path, web_port: int, grpc_port: int) -> subprocess.Popen:
    """The web viewer and the recording, served on loopback (a child process to stop)."""
    return subprocess.Popen(
        [
            *recording.rerun_cli(),
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--web-viewer-port",
            str(web_port),
            "--port",
            str(grpc_port),
            str(rrd),
        ],
        stdin=subprocess.DEVNULL,
        start_new_session=True,  # its own group: stopped with everything it starts
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.view", description=__doc__.split("\n\n")[0])
    p.add_argument("run", help="a run folder")
    p.add_argument("--web", action="store_true", help="serve the web viewer on loopback instead of the native one")
    p.add_argument("--web-port", type=int, default=9090, help="the web viewer's HTTP port (default 9090)")
    p.add_argument("--grpc-port", type=int, default=9876, help="the port the recording is served on (default 9876)")
    a = p.parse_args(argv)
    try:
        rrd = recording_of(Path(a.run))
    except (ViewError, recording.RecordingUnavailable, scenario_mod.ScenarioError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    web = a.web or not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if not web:
        return subprocess.call([*recording.rerun_cli(), str(rrd)])
    proc = serve_web(rrd, a.web_port, a.grpc_port)
    print(f"viewer: {recording.web_url(a.web_port, a.grpc_port)}", flush=True)

    def stop(*_: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    try:
        return proc.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


if __name__ == "__main__":
    sys.exit(main())
