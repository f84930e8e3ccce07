"""Regression flights through the real launcher: processes, UDP and MAVLink on loopback, lockstep."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aircraft import model as aircraft_model
from bridge import lanes, trajectory
from sil import launch, runfolder
from sil import scenario as scenario_mod
from tests.conftest import assert_near_documented, children_of, documented_scenario_figures

X8_ROTORS = len(aircraft_model.load().rotors)  # the default airframe's rotor records

pytestmark = pytest.mark.flight
SCENARIOS = sorted(scenario_mod.SCENARIO_DIR.glob("*.toml"))


def _no_children():
    left = children_of(os.getpid())
    assert not left, f"processes left behind: {left}"


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_scenario_meets_its_expectations(path, tmp_path):
    res = launch.run(scenario=path, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    assert res.checks, f"{path.name} has no [expect] table"
    failed = [f"{name}: {text}" for name, text, ok in res.checks if not ok]
    assert not failed, failed
    assert all(link["lost"] == 0 for link in res.metrics["links"])
    documented = documented_scenario_figures().get(path.stem)
    if documented:  # docs/scenarios.md's table quotes this flight's figures
        steady, settle = documented["sil"]
        assert_near_documented(steady, res.metrics["steady_error_m"], f"{path.stem} SIL steady error")
        assert_near_documented(settle, res.metrics["settle_time_s"], f"{path.stem} SIL settle time")
    if path.stem == "diamond_circle":  # the README quotes it too
        import re

        quoted = re.search(
            r"steady error ([\d.]+) m in the SIL", (Path(__file__).resolve().parents[1] / "README.md").read_text()
        ).group(1)
        assert abs(res.metrics["steady_error_m"] - float(quoted)) <= 0.0005
    _no_children()


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    return launch.run(out=tmp_path_factory.mktemp("paper") / "run", plots=True)


def test_paper_triangle_run_folder(paper_run):
    out, m = paper_run.out, paper_run.metrics
    for name in (
        "scenario.toml",
        "trajectory.csv",
        "metrics.json",
        "flight.tlog",
        "time_response.png",
        "xy.png",
        "formation_error.png",
    ):
        assert (out / name).stat().st_size > 0, name
    assert m["steady_error_m"] < 0.02 and m["settle_time_s"] < 5.0
    assert m["max_tilt_deg"] <= 30.0 and 2.0 <= m["thrust_min_n"] and m["thrust_max_n"] <= 40.0
    for key in ("vehicles", "duration_s", "law", "gains", "wind", "settle_band_m", "wall_s", "realtime_factor"):
        assert key in m
    names = {link["link"] for link in m["links"]}
    assert {"leader->vehicle2", "leader->vehicle3", "controller1->sim1", "sim3->controller3"} <= names
    for link in m["links"]:
        assert link["sent"] > 1700 and link["lost"] == 0 and link["max_latency_ms"] is not None
    traj = trajectory.read(out / "trajectory.csv")
    assert len(traj["t_s"]) == 3 * (20 * 90 + 1)
    resolved = scenario_mod.load(out / "scenario.toml")
    assert resolved.vehicles == 3 and resolved.formation.eta_m == 2.6


def test_metrics_read_back_from_the_run_folder_are_the_flights(paper_run):
    """metrics.json is computed from the trajectory lines in memory; computing it again from
    the files of the run folder (as for an interrupted or older run) gives the same figures."""
    out = paper_run.out
    sc = scenario_mod.load(out / "scenario.toml")
    again = runfolder.metrics(
        out, sc, wall_s=paper_run.metrics["wall_s"], realtime=False, gains=paper_run.metrics["gains"]
    )
    stored = json.loads((out / "metrics.json").read_text())
    for key, value in again.items():
        assert json.loads(json.dumps(value, default=str)) == stored[key], key


def test_mavlogdump_reads_the_tlog(paper_run):
    dump = subprocess.run(
        [
            sys.executable,
            "-m",
            "pymavlink.tools.mavlogdump",
            "--types",
            "HEARTBEAT,LOCAL_POSITION_NED",
            "--show-source",
            str(paper_run.out / "flight.tlog"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert dump.returncode == 0, dump.stderr
    lines = dump.stdout.splitlines()
    assert sum("LOCAL_POSITION_NED" in ln for ln in lines) >= 1801  # the leader's 90 Hz link at least
    for sysid in (1, 2, 3):
        assert any("HEARTBEAT" in ln and f"srcSystem={sysid} " in ln for ln in lines), sysid


def test_same_seed_gives_the_same_trajectory_bytes(tmp_path):
    a = launch.run(duration_s=4.0, seed=7, out=tmp_path / "a", plots=False, rrd=False)
    b = launch.run(duration_s=4.0, seed=7, out=tmp_path / "b", plots=False, rrd=False)
    assert a.returncode == b.returncode == 0
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()


def test_a_flight_without_its_tlog_and_trajectory_is_the_same_flight(tmp_path):
    """A sweep's flight, whose run folder is not kept, in its pack: no tlog and no
    trajectory.csv are written, and nothing else changes: the same metrics, and the rows the
    same trajectory.csv bytes once merged."""
    a = launch.run(duration_s=4.0, seed=7, out=tmp_path / "a", plots=False, rrd=False)
    b = launch.run(
        duration_s=4.0, seed=7, out=tmp_path / "b", plots=False, rrd=False, tlog=False, trajectory=False, pack=3
    )
    assert a.returncode == b.returncode == 0, (a.error, b.error)
    assert (tmp_path / "a" / "flight.tlog").stat().st_size > 0 and not list((tmp_path / "b").glob("*.tlog"))
    assert not (tmp_path / "b" / "trajectory.csv").exists()
    sc = scenario_mod.load(tmp_path / "b" / "scenario.toml")
    runfolder.merge_trajectory(tmp_path / "b", sc)
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()
    names = trajectory.columns(X8_ROTORS)
    picks = [names.index(c) for c in trajectory.METRIC_COLUMNS]
    for raw in trajectory.read_rows(tmp_path / "b" / "vehicle2.rows", X8_ROTORS):
        full = trajectory.derive(raw, sc.formation_model, X8_ROTORS)
        assert trajectory.derive_metric_columns(raw, sc.formation_model) == tuple(full[k] for k in picks)
    for key, value in a.metrics.items():
        if key not in ("wall_s", "realtime_factor", "startup_s", "pack", "links", "recording"):
            assert b.metrics[key] == value, key
    assert [(x["link"], x["sent"], x["lost"]) for x in a.metrics["links"]] == [
        (x["link"], x["sent"], x["lost"]) for x in b.metrics["links"]
    ]
    _no_children()


def test_the_merged_columns_are_what_the_file_gives_back(tmp_path):
    """merge_trajectory returns every column of the trajectory.csv it writes, each value
    what trajectory.read() reads back (to the bit; an empty cell NaN in both), so that the
    recording and the figures are drawn from the file's own numbers without parsing it.
    A mixed fleet (quads behind the octocopter) leaves throttle cells empty."""
    mixed = tmp_path / "mixed.toml"
    mixed.write_text('name = "mixed"\nduration_s = 2.0\nvehicle = ["gyro200_x8", "iris", "iris"]\n')
    a = launch.run(scenario=mixed, out=tmp_path / "a", plots=False, rrd=False)
    assert a.returncode == 0, a.error
    sc = scenario_mod.load(tmp_path / "a" / "scenario.toml")
    merged = runfolder.merge_trajectory(tmp_path / "a", sc)
    read = trajectory.read(tmp_path / "a" / "trajectory.csv")
    assert set(read) <= set(merged)
    for name, column in read.items():
        assert column.tobytes() == merged[name].tobytes(), name
    assert np.isnan(read["T5"][read["vehicle"] == 3]).all()
    _no_children()


def test_rounding_to_six_decimals_is_what_the_csv_gives_back():
    """merge_trajectory(write=False) rounds with round(x, 6) where the file holds "%.6f" % x."""
    rng = np.random.default_rng(3)
    values = [
        *(rng.standard_normal(20000) * 10.0 ** rng.integers(-9, 6, 20000)),
        0.0,
        -0.0,
        5e-7,
        -5e-7,
        1.5e-6,
        2.5e-6,
        0.1234565,
        123.4567885,
        1e300,
        -1e-300,
    ]
    for x in map(float, values):
        assert round(x, 6) == float("%.6f" % x) and math.copysign(1, round(x, 6)) == math.copysign(
            1, float("%.6f" % x)
        ), x


def test_rounding_a_whole_column_gives_round_s_own_bits():
    """trajectory.round_as_written(a) is round(x, 6) of each element, to the bit (the sign of
    zero included): random magnitudes, values at a tie of the sixth decimal and one or two
    ulps either side, the very large, the not finite."""
    rng = np.random.default_rng(11)
    k = rng.integers(-(10**9), 10**9, 20000)
    ties = (k + 0.5) / 1e6
    values = np.concatenate(
        [
            rng.standard_normal(50000) * 10.0 ** rng.integers(-9, 10, 50000),
            ties,
            np.nextafter(ties, np.inf),
            np.nextafter(ties, -np.inf),
            np.nextafter(np.nextafter(ties, np.inf), np.inf),
            np.nextafter(np.nextafter(ties, -np.inf), -np.inf),
            [
                0.0,
                -0.0,
                5e-7,
                -5e-7,
                -1e-7,
                1.5e-6,
                2.5e-6,
                0.1234565,
                123.4567885,
                2.0**52 / 1e6,
                4.6e9,
                -9e15,
                1e300,
                -1e-300,
                np.inf,
                -np.inf,
            ],
        ]
    )
    got = trajectory.round_as_written(values)
    want = np.array([round(float(x), 6) for x in values])
    assert got.shape == values.shape
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    assert np.isnan(trajectory.round_as_written([1.0, np.nan])[1])
    assert trajectory.round_as_written(np.zeros((0, 8))).shape == (0, 8)


def test_paper_law_shows_the_ramp_lag_in_sil(tmp_path):
    res = launch.run(law="paper", out=tmp_path / "run", plots=False, rrd=False)
    g = res.metrics["gains"]
    predicted = g["k4"] * 0.5 / g["k3"]
    traj = trajectory.read(res.out / "trajectory.csv")
    late = traj["t_s"] >= 15.0
    for v in (1, 2, 3):
        sel = late & (traj["vehicle"] == v)
        lag = np.mean(traj["xd_east_m"][sel] - traj["x_east_m"][sel])
        assert lag == pytest.approx(predicted, rel=0.05)
    assert res.metrics["steady_error_m"] == pytest.approx(5 * predicted, rel=0.05)


def test_lanes_change_the_order_of_work_not_the_flight(tmp_path):
    """Lanes (bridge/lanes.py) against the kernel's own interleaving, with every leader-link
    fault on so that batched samples meet loss, delay, duplicates and reordering."""
    kw = dict(
        vehicles=4,
        duration_s=3.0,
        law="paper",
        turbulence="moderate",
        wind_speed=3.0,
        link_loss=0.1,
        link_delay_ms=30.0,
        link_duplicate=0.05,
        link_reorder=0.1,
        plots=False,
        rrd=False,
    )
    a = launch.run(out=tmp_path / "lanes", **kw)
    b = launch.run(out=tmp_path / "kernel", use_lanes=False, **kw)
    assert a.returncode == b.returncode == 0, (a.error, b.error)
    assert (tmp_path / "lanes" / "trajectory.csv").read_bytes() == (tmp_path / "kernel" / "trajectory.csv").read_bytes()
    reports = [json.loads((tmp_path / "lanes" / f"vehicle{i}.json").read_text()) for i in range(1, 5)]
    cpus = sorted(os.sched_getaffinity(0))
    for i, rep in enumerate(reports, start=1):
        assert rep["lane"]["batch"] == lanes.BATCH
        assert rep["lane"]["cpus"] == [cpus[(i - 1) % len(cpus)]]  # pinned to its lane's CPU
    # the same samples met the same fates
    fates = [
        [
            (link["link"], link["delivered"], link["injected_loss"])
            for link in run.metrics["links"]
            if "delivered" in link
        ]
        for run in (a, b)
    ]
    assert fates[0] == fates[1] and len(fates[0]) == 3
    assert json.loads((tmp_path / "kernel" / "vehicle1.json").read_text())["lane"] is None
    _no_children()


@pytest.mark.parametrize("n", [1, 10])
def test_fleet_sizes_fly_and_converge(n, tmp_path):
    res = launch.run(vehicles=n, duration_s=14.0, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    assert res.metrics["steady_error_m"] / n < 0.01  # per vehicle, drag included
    assert res.metrics["settle_time_s"] is not None
    assert res.metrics["link_loss_total"] == 0
    _no_children()


def _launcher(tmp_path, *args):
    return subprocess.Popen(
        [sys.executable, "-m", "bridge.launch", "--out", str(tmp_path / "run"), "--no-plots", "--no-rrd", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_for_rows(path: Path, rows: int, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and len(trajectory.read_rows(path, X8_ROTORS)) > rows:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} never reached {rows} rows")


def test_ctrl_c_stops_everything_and_leaves_readable_logs(tmp_path):
    p = _launcher(tmp_path, "--duration", "600")
    try:
        _wait_for_rows(tmp_path / "run" / "vehicle3.rows", 200)
        os.kill(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode != 0 and "interrupted" in out
    assert not children_of(p.pid)
    traj = trajectory.read(tmp_path / "run" / "trajectory.csv")
    assert set(np.unique(traj["vehicle"]).astype(int)) == {1, 2, 3}
    dump = subprocess.run(
        [sys.executable, "-m", "pymavlink.tools.mavlogdump", str(tmp_path / "run" / "flight.tlog")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert dump.returncode == 0 and "LOCAL_POSITION_NED" in dump.stdout


@pytest.mark.parametrize(
    "args,field",
    [
        (["--vehicles", "0"], "vehicles"),
        (["--duration", "-1"], "duration_s"),
        (["--wind", "-3"], "speed_m_s"),
        (["--gcs", "tcp:1.2.3.4:5"], "--gcs"),
        (["--api-port-base", "80"], "--api-port-base must be 0 (none) or a port in [1024"),
        (["--scenario", "/nonexistent.toml"], "does not exist"),
    ],
)
def test_bad_options_are_named_before_anything_starts(args, field, tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "bridge.launch", "--out", str(tmp_path / "run"), *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2
    assert field in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "run").exists()


def test_an_out_folder_that_cannot_be_made_is_named_with_why(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    assert launch.main(["--out", str(blocker), "--duration", "1"]) == 2
    assert f"--out {blocker}: a file of that name is in the way" in capsys.readouterr().err
    assert launch.main(["--out", str(blocker / "run"), "--duration", "1"]) == 2
    assert f"--out {blocker / 'run'}: cannot make the folder (Not a directory)" in capsys.readouterr().err
    assert blocker.read_text() == "not a folder\n"


def test_unknown_scenario_key_is_rejected(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[formation]\nspeed_m_s = 0.5\nsped = 1\n')
    with pytest.raises(scenario_mod.ScenarioError, match="unknown key 'sped'"):
        launch.run(scenario=bad, out=tmp_path / "run")


def test_check_fails_the_command_when_an_expectation_fails(tmp_path):
    strict = tmp_path / "strict.toml"
    strict.write_text('name = "strict"\nduration_s = 3.0\n[expect]\nsteady_error_max_m = 1e-9\n')
    assert launch.main(["--scenario", str(strict), "--out", str(tmp_path / "a"), "--no-plots", "--no-rrd"]) == 0
    assert (
        launch.main(["--scenario", str(strict), "--out", str(tmp_path / "b"), "--no-plots", "--no-rrd", "--check"]) == 1
    )
