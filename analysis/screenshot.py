"""A screenshot of Rerun's web viewer over a flight: the README's picture, made again.

    python -m analysis.screenshot                            # flies v_five, writes docs/web_viewer.png
    python -m analysis.screenshot --run RUN_DIR --out shot.png

Flies a shipped scenario in lockstep (or takes a run folder), serves its flight.rrd with
`analysis.view --web` on loopback, and drives headless Chromium over the DevTools protocol
(a WebSocket; the few frames it needs are written here, on the standard library): it opens
the viewer, waits while the viewer's WebAssembly compiles and the scene draws (about 35 s on
2 cores, with the software renderer), and captures the page once it shows a scene rather than the splash (`is_scene`)
and keeps still (or has shown it for SCENE_POLLS captures in a row). Needs Chromium (Debian: `apt-get
install chromium`) and the view extra.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np

from analysis import view as view_mod
from sil import launch, live, recording

DEFAULT_SCENARIO = "v_five"
DEFAULT_OUT = Path("docs/web_viewer.png")
WINDOW = (1600, 900)  # px
# Headless Chromium renders WebGL only through SwiftShader, the software renderer.
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
    "--no-first-run",
    "--disable-extensions",
)
SETTLE_TIMEOUT_S = 240.0  # a bound on a hang: the viewer's first draw takes about 35 s here
POLL_S = 5.0
SCENE_POLLS = 3  # captures in a row showing the scene that are enough when it never keeps still
SCENE_COLOURS_MIN = 400  # distinct colours: the splash has a few dozen, a drawn scene thousands


class ScreenshotError(RuntimeError):
    """The screenshot could not be made; the message says why."""


def colours(png: Path | bytes) -> int:
    """The number of distinct colours of a PNG image."""
    import io

    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png) if isinstance(png, bytes) else png, format="png")
    rgb = np.round(np.asarray(img)[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
    return len(np.unique(rgb, axis=0))


def is_scene(png: Path | bytes) -> bool:
    """True when a viewer screenshot shows a drawn scene (the 3D view, plots, text), not the
    splash or a blank page: judged by its number of distinct colours."""
    return colours(png) >= SCENE_COLOURS_MIN


class _WebSocket:
    """A WebSocket client of the DevTools protocol: text frames, masked as a client must."""

    def __init__(self, url: str):
        u = urllib.parse.urlparse(url)
        self.sock = socket.create_connection((u.hostname, u.port), timeout=60)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                f"GET {u.path} HTTP/1.1\r\nHost: {u.hostname}:{u.port}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
            ).encode()
        )
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ScreenshotError("Chromium closed the DevTools connection during the handshake")
            head += chunk
        if b" 101 " not in head.split(b"\r\n", 1)[0]:
            raise ScreenshotError(f"Chromium refused the DevTools WebSocket: {head.splitlines()[0]!r}")
        self.buf = head.split(b"\r\n\r\n", 1)[1]
        self.next_id = 0

    def _read(self, n: int) -> bytes:
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 20)
            if not chunk:
                raise ScreenshotError("Chromium closed the DevTools connection")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def _send_frame(self, opcode: int, payload: bytes) -> None:
        n = len(payload)
        head = bytes([0x80 | opcode])
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 1 << 16:
            head += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            head += bytes([0x80 | 127]) + struct.pack(">Q", n)
        mask = os.urandom(4)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(head + mask + masked)

    def _message(self) -> str:
        parts = []
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            payload = self._read(n)  # a server's frames are not masked
            opcode = b0 & 0x0F
            if opcode == 9:  # ping
                self._send_frame(10, payload)
                continue
            if opcode == 8:
                raise ScreenshotError("Chromium closed the DevTools connection")
            parts.append(payload)
            if b0 & 0x80:
                return b"".join(parts).decode()

    def call(self, method: str, **params) -> dict:
        """One DevTools command; its result (events that arrive before it are skipped)."""
        self.next_id += 1
        self._send_frame(1, json.dumps({"id": self.next_id, "method": method, "params": params}).encode())
        while True:
            reply = json.loads(self._message())
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise ScreenshotError(f"DevTools {method}: {reply['error']}")
                return reply.get("result", {})

    def close(self) -> None:
        self.sock.close()


def _page_socket(port: int, deadline: float) -> str:
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                pages = [t for t in json.loads(r.read()) if t.get("type") == "page"]
            if pages:
                return pages[0]["webSocketDebuggerUrl"]
        except OSError:
            pass
        time.sleep(0.5)
    raise ScreenshotError("Chromium's DevTools endpoint did not answer")


def capture(url: str, out: Path, chromium: str, log=print) -> Path:
    """`url` in headless Chromium, captured to `out` (PNG) once the scene is drawn and still."""
    devtools = live.free_port()
    profile = tempfile.mkdtemp(prefix="formation-sil-chromium-")
    proc = subprocess.Popen(
        [
            chromium,
            *CHROMIUM_FLAGS,
            f"--window-size={WINDOW[0]},{WINDOW[1]}",
            f"--remote-debugging-port={devtools}",
            f"--user-data-dir={profile}",
            "about:blank",
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    ws = None
    try:
        deadline = time.monotonic() + SETTLE_TIMEOUT_S
        ws = _WebSocket(_page_socket(devtools, deadline))
        ws.call(
            "Emulation.setDeviceMetricsOverride", width=WINDOW[0], height=WINDOW[1], deviceScaleFactor=1, mobile=False
        )
        ws.call("Page.navigate", url=url)
        last, drawn = None, 0
        started = time.monotonic()
        while time.monotonic() < deadline:
            time.sleep(POLL_S)
            png = base64.b64decode(ws.call("Page.captureScreenshot", format="png")["data"])
            n = colours(png)
            scene = n >= SCENE_COLOURS_MIN
            log(f"  {time.monotonic() - started:5.0f} s: {n} colours, {'a scene' if scene else 'not drawn yet'}")
            drawn = drawn + 1 if scene else 0
            if scene and (png == last or drawn >= SCENE_POLLS):  # still, or drawn for a while (it may play)
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_bytes(png)
                return out
            last = png if scene else None
        raise ScreenshotError(f"the viewer showed no still scene within {SETTLE_TIMEOUT_S:.0f} s")
    finally:
        if ws is not None:
            ws.close()
        live.stop_group(proc)
        shutil.rmtree(profile, ignore_errors=True)


def run(scenario: str = DEFAULT_SCENARIO, run_dir: Path | None = None, out: Path = DEFAULT_OUT, log=print) -> Path:
    """The screenshot of `run_dir`'s flight (or of `scenario`, flown for it), at `out`."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if chromium is None:
        raise ScreenshotError("needs Chromium on the PATH (Debian: apt-get install chromium)")
    with tempfile.TemporaryDirectory(prefix="formation-sil-shot-") as tmp:
        if run_dir is None:
            log(f"flying {scenario} ...")
            res = launch.run(scenario=scenario, out=Path(tmp) / "run", plots=False, tlog=False)
            if res.returncode:
                raise ScreenshotError(f"the flight failed: {res.error}")
            run_dir = res.out
        rrd = view_mod.recording_of(Path(run_dir))
        web, grpc = live.free_port(), live.free_port()
        server = view_mod.serve_web(rrd, web, grpc)
        try:
            log(f"serving {rrd}; waiting for the viewer to draw ...")
            return capture(recording.web_url(web, grpc), Path(out), chromium, log)
        finally:
            live.stop_group(server)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.screenshot", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--scenario", default=DEFAULT_SCENARIO, help=f"a shipped scenario to fly (default {DEFAULT_SCENARIO})"
    )
    p.add_argument("--run", default=None, help="a run folder to show instead of flying one")
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"the PNG to write (default {DEFAULT_OUT})")
    a = p.parse_args(argv)
    try:
        path = run(a.scenario, Path(a.run) if a.run else None, Path(a.out))
    except (ScreenshotError, view_mod.ViewError, recording.RecordingUnavailable, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
