"""Instructions a vehicle-period costs: the floor and a lockstep pack, counted, not timed.

    python -c "from analysis import instructions; print(instructions.measure())"

A timed figure moves with the host (these machines' speed moves by 3x between runs, and
by 1.5x within one); the number of user-space instructions a piece of code runs does not.
Valgrind's cachegrind counts them (without its cache model: `--cache-sim=no`), and what it
counts of a flight is the same to within 0.3 % from run to run. So this module gives
the benchmark (`python -m bridge.bench`) a figure of the SIL's own cost that holds on any
host: the instructions of one vehicle-period

- of the floor (`analysis.bench.floor_once`: the same FDMs and per-vehicle steps in one
  process, no sockets), and
- of a lockstep pack (`python -m sil.pack`: each vehicle's sim node and controller node in
  one process, the X-Plane datagrams between them, the MAVLink leader link, rows, tlog,
  telemetry), all N vehicles in one pack, fed its GO line as the launcher would;

and their ratio. Each is the difference of two flights of different lengths (`short_s`,
`long_s`) over the vehicle-periods between them, so start-up (imports, JSBSim's loading)
drops out. It counts instructions only: what the caches and the kernel add to the time is
not in it (bench.py's timed figures have that).

Needs `valgrind` on the PATH; `available()` says whether it is. Two flights run at a time.
Under valgrind a flight runs about 30 times slower: `measure()` takes about two minutes.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import tomli_w

from sil import scenario as scenario_mod

_TOOL = ["valgrind", "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null"]
_REFS = re.compile(r"I\s+refs:\s+([\d,]+)")
# What would make two counts of the same flight differ: string hashing, and OpenBLAS's
# worker threads, which spin on the wall clock after numpy's first matrix call.
_STEADY_ENV = {"PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"}
_ROOT = Path(__file__).resolve().parent.parent
_TIMEOUT_S = 1800.0


class InstructionCountError(RuntimeError):
    """A counted flight failed, or valgrind's summary was not in its output."""


def available() -> bool:
    """Whether valgrind is on the PATH."""
    return shutil.which("valgrind") is not None


def _env(tree: Path = _ROOT) -> dict[str, str]:
    """The environment of a counted child: the steady settings, and `tree`'s code first."""
    return dict(os.environ, **_STEADY_ENV, PYTHONPATH=str(tree))


def _refs(text: str, what: str) -> int:
    m = _REFS.search(text)
    if m is None:
        raise InstructionCountError(f"{what}: no instruction count in valgrind's output:\n{text[-2000:]}")
    return int(m.group(1).replace(",", ""))


_FLOOR = (
    "try:\n    from analysis.bench import floor_once\n"
    "except ImportError:\n    from bridge.bench import floor_once\n"  # where older revisions kept it
    "import controllers\n"
    "floor_once({n}, {d!r})\n"
    "print(controllers.__file__)\n"
)


def floor_count(n: int, duration_s: float, tree: Path = _ROOT) -> int:
    """Instructions of one process flying the floor, `floor_once(n, duration_s)`, of the code
    in the checkout `tree` (default this one), start-up included."""
    p = subprocess.run(
        [*_TOOL, sys.executable, "-c", _FLOOR.format(n=n, d=duration_s)],
        env=_env(tree),
        cwd=tree,
        capture_output=True,
        text=True,
        timeout=_TIMEOUT_S,
    )
    if p.returncode:
        raise InstructionCountError(f"the floor of {tree}, {n} vehicles, {duration_s} s, failed:\n{p.stderr[-2000:]}")
    where = Path(p.stdout.split()[-1]).resolve()
    if not where.is_relative_to(Path(tree).resolve()):
        raise InstructionCountError(f"the floor of {tree} imported {where}, not the tree's own code")
    return _refs(p.stderr, f"the floor of {tree}")


def pack_count(n: int, duration_s: float) -> int:
    """Instructions of one lockstep pack process flying vehicles 1..n of the default
    scenario for `duration_s`, start-up included (its run folder is thrown away)."""
    sc = scenario_mod.with_overrides(scenario_mod.load(), vehicles=n, duration_s=duration_s)
    with tempfile.TemporaryDirectory(prefix="sil-instructions-") as tmp:
        toml = Path(tmp) / "scenario.toml"
        with open(toml, "wb") as fh:
            tomli_w.dump(sc.to_dict(), fh)
        args = ["-m", "sil.pack", "--vehicles", f"1-{n}", "--scenario", str(toml), "--out", tmp, "--gcs", "none"]
        p = subprocess.Popen(
            [*_TOOL, sys.executable, *args],
            env=_env(),
            cwd=_ROOT,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            assert p.stdin is not None and p.stdout is not None
            ready = p.stdout.readline().split()
            if not ready or ready[0] != "READY":
                raise InstructionCountError(f"pack of {n} vehicles did not start: {p.communicate()[1][-2000:]}")
            host, ports = ready[1], [int(x) for x in ready[2:]]
            mav = {v: ports[3 * (v - 1) + 1] for v in range(1, n + 1)}  # sim, MAVLink, X-Plane client per vehicle
            go = {
                "epoch_us": 0,
                "phase_s": 0.0,
                "view": None,
                "vehicles": {str(v): {"followers": [[host, mav[j]] for j in sc.heard_by(v)], "api": None} for v in mav},
            }
            p.stdin.write("GO " + json.dumps(go) + "\n")
            p.stdin.flush()
            _, err = p.communicate(timeout=_TIMEOUT_S)  # STATUS lines and DONE on stdout; valgrind's summary on stderr
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
        if p.returncode:
            raise InstructionCountError(f"pack of {n} vehicles, {duration_s} s, failed:\n{err[-2000:]}")
        return _refs(err, f"pack of {n} vehicles")


def per_vehicle_period(counts: tuple[int, int], n: int, short_s: float, long_s: float, rate_hz: float) -> float:
    """Instructions per vehicle-period from the counts of a short and a long flight."""
    short, long = counts
    return (long - short) / (n * rate_hz * (long_s - short_s))


def _piece_calls() -> dict:
    """The parts of one vehicle's control period, as bench.pieces() times them: name -> a
    call of it on a hovering vehicle's state (and "nothing", the loop's own cost)."""
    from bridge import mavlink_io, trajectory, xplane
    from controllers.cascade import VehicleController
    from controllers.law import Reference, VehicleState
    from nodes.fdm import Multirotor

    o = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9)
    flat = o.flat_state()
    pkt = xplane.encode_state_flat(flat[0], 0.0, *flat[1:])
    s = xplane.decode_state(pkt)
    c = VehicleController(o.model)
    thr = (0.1,) * len(o.model.rotors)
    mav = mavlink_io.encoder(1)
    lpn = mavlink_io.encode_local_position(mav, 1.0, s.r, s.v)
    frame = xplane.encode_throttles(thr, 1 / 90)
    raw = (1.0, 1, s.r, s.v, s.euler_ned, s.w, s.throttles, 20.9, (1.0, 2.0, 3.0))
    hover = Reference((0.0, 0.0, 2.0))
    return {
        "nothing": lambda: None,
        "fdm_step_4x360Hz": lambda: o.step(4),
        "fdm_state_read": o.flat_state,
        "control_law": lambda: c.step(VehicleState(0.0, s.r, s.v, s.R, s.w), hover),
        "xplane_encode_state": lambda: xplane.encode_state_flat(flat[0], 0.0, *flat[1:]),
        "xplane_decode_state": lambda: xplane.decode_state(pkt),
        "xplane_encode_throttles": lambda: xplane.encode_throttles(thr, 1 / 90),
        "xplane_decode_throttles": lambda: xplane.decode_throttles(frame),
        "mavlink_encode_lpn": lambda: mavlink_io.encode_local_position(mav, 1.0, s.r, s.v),
        "mavlink_decode_lpn": lambda: mavlink_io.fast_local_positions(lpn),
        "row_pack": lambda: trajectory.pack_raw(*raw),
    }


PIECES = (
    "fdm_step_4x360Hz",
    "fdm_state_read",
    "control_law",
    "xplane_encode_state",
    "xplane_decode_state",
    "xplane_encode_throttles",
    "xplane_decode_throttles",
    "mavlink_encode_lpn",
    "mavlink_decode_lpn",
    "row_pack",
)


def _piece_count(name: str, calls: int) -> int:
    p = subprocess.run(
        [*_TOOL, sys.executable, "-m", "analysis.instructions", "piece", name, str(calls)],
        env=_env(),
        cwd=_ROOT,
        capture_output=True,
        text=True,
        timeout=_TIMEOUT_S,
    )
    if p.returncode:
        raise InstructionCountError(f"piece {name} failed:\n{p.stderr[-2000:]}")
    return _refs(p.stderr, f"piece {name}")


def pieces(calls: int = 10_000) -> dict[str, int]:
    """Instructions of one call of each part of a control period (PIECES), alone: the
    difference of `calls` + 1000 calls and 1000, less the loop's own cost per call."""
    names = ("nothing", *PIECES)
    jobs = [(name, k) for name in names for k in (1000, 1000 + calls)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        got = list(pool.map(lambda job: _piece_count(*job), jobs))
    per = {name: (got[2 * i + 1] - got[2 * i]) / calls for i, name in enumerate(names)}
    return {name: round(per[name] - per["nothing"]) for name in PIECES}


def measure(n: int = 3, short_s: float = 2.0, long_s: float = 20.0) -> dict:
    """The instructions of one vehicle-period of the floor and of a lockstep pack of n
    vehicles, and the pack's over the floor's; raises InstructionCountError without valgrind."""
    if not available():
        raise InstructionCountError("valgrind is not on the PATH: the instruction counts need it")
    rate = scenario_mod.load().control_rate_hz
    jobs = [(floor_count, short_s), (floor_count, long_s), (pack_count, short_s), (pack_count, long_s)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        got = list(pool.map(lambda job: job[0](n, job[1]), jobs))
    floor = per_vehicle_period((got[0], got[1]), n, short_s, long_s, rate)
    pack = per_vehicle_period((got[2], got[3]), n, short_s, long_s, rate)
    return {
        "vehicles": n,
        "flights_s": [short_s, long_s],
        "floor_per_vehicle_period": round(floor),
        "pack_per_vehicle_period": round(pack),
        "pack_over_floor": round(pack / floor, 3),
    }


def _main(argv: list[str]) -> int:
    """`piece NAME CALLS`: call one of the pieces CALLS times (what pieces() counts)."""
    if len(argv) != 3 or argv[0] != "piece":
        print("usage: python -m analysis.instructions piece NAME CALLS", file=sys.stderr)
        return 2
    call = _piece_calls()[argv[1]]
    for _ in range(int(argv[2])):
        call()
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
