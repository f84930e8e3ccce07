"""Sweeps: the sweep file checked before anything flies, and real SIL flights on a Dask LocalCluster
(on loopback): rows, resume, a refused change, a failed flight as a row, and Ctrl-C."""

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from analysis import sweep, sweep_spec
from sil import launch
from tests.conftest import children_of, stop_sessions


@contextlib.contextmanager
def _law_module(tmp_path, monkeypatch, name, text):
    """A law module `name` outside the project, found by this process (which checks the law
    before anything flies) and by the flights' (through PYTHONPATH)."""
    folder = tmp_path / "laws"
    folder.mkdir(exist_ok=True)
    (folder / f"{name}.py").write_text(text)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(folder), os.environ.get("PYTHONPATH", "")]))
    sys.path.insert(0, str(folder))
    try:
        yield
    finally:
        sys.path.remove(str(folder))


def _spec(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_points_grid_random_and_repeats_with_independent_streams(tmp_path):
    base = 'scenario = "paper_triangle"\nrepeats = 2\nseed = 7\n[grid]\n"wind.speed_m_s" = [0.0, 2.0]\nlaw = ["tracking", "paper"]\n'
    one = sweep_spec.load(
        _spec(tmp_path, base + '[random]\nsamples = 3\n"wind.from_deg" = { uniform = [0.0, 360.0] }\n')
    )
    pts = one.check()
    assert len(pts) == 2 * 2 * 3 * 2 and len({p.key for p in pts}) == len(pts)
    assert sorted({p.seed for p in pts}) == [7, 8]  # the same seeds at every point
    two = sweep_spec.load(
        _spec(
            tmp_path,
            base + '[random]\nsamples = 3\n"links.leader.loss" = { choice = [0.0, 0.1] }\n'
            '"wind.from_deg" = { uniform = [0.0, 360.0] }\n',
            "t.toml",
        )
    )
    assert two.draws()["wind.from_deg"] == one.draws()["wind.from_deg"]  # a new field leaves the others' draws
    assert all(0.0 <= v < 360.0 for v in one.draws()["wind.from_deg"])
    assert set(two.draws()["links.leader.loss"]) <= {0.0, 0.1}
    assert one.fingerprint != two.fingerprint
    d = one.scenario_dict(pts[-1])
    assert d["law"] == {"name": "paper"} and d["wind"]["speed_m_s"] == 2.0 and d["seed"] == 8


@pytest.mark.parametrize(
    "text, words",
    [
        ('[grid]\n"wind.gust" = [1.0]\n', "no field 'gust' in 'wind'"),
        ('[grid]\n"weather.speed" = [1.0]\n', "no table 'weather'"),
        ('[grid]\n"wind.turbulence" = ["hurricane"]\n', "wind.turbulence = 'hurricane' is not a scenario"),
        ('[grid]\nlaw = ["nosuchlaw"]\n', "law = 'nosuchlaw'"),
        ("[grid]\nseed = [1, 2]\n", "flight seeds come from"),
        ('[random]\n"wind.from_deg" = { uniform = [0.0, 360.0] }\n', "needs samples = N"),
        ('[random]\nsamples = 2\n"wind.from_deg" = { gamma = [1.0, 2.0] }\n', "must be one of"),
        ('[random]\nsamples = 2\n"wind.from_deg" = { uniform = [5.0, 1.0] }\n', "low < high"),
        ("repeats = 0\n", "repeats must be a whole number >= 1"),
        ('colour = "red"\n', "unknown key 'colour'"),
    ],
)
def test_a_bad_sweep_file_is_named_before_anything_flies(tmp_path, text, words):
    with pytest.raises(sweep_spec.SweepError, match=words.replace("(", r"\(").replace("[", r"\[")):
        sweep_spec.load(_spec(tmp_path, 'scenario = "paper_triangle"\n' + text)).check()


def test_an_unknown_scenario_is_named(tmp_path):
    with pytest.raises(sweep_spec.SweepError, match="neither a file nor one of"):
        sweep_spec.load(_spec(tmp_path, 'scenario = "nowhere"\n'))


def test_the_wind_study_sweep_file_is_the_studys_own_sweep():
    """runs/sweeps/wind_study.toml, the guide's first command, flies the points that
    analysis.wind_study flies, under the same fingerprint (so either resumes the other)."""
    from analysis import wind_study

    path = Path(__file__).resolve().parents[1] / "runs" / "sweeps" / "wind_study.toml"
    from_file, study = sweep_spec.load(path), sweep_spec.from_dict(wind_study.sweep_table(), "wind study")
    assert from_file.points() == study.points() and len(study.points()) == 9
    assert from_file.fingerprint == study.fingerprint
    assert [p.key for p in from_file.check()] == [p.key for p in study.points()]


def test_plots_have_an_axis_for_each_numeric_field_that_varies(tmp_path):
    def row(speed, law):
        return {
            "error": "",
            "values": [["wind.speed_m_s", speed], ["wind.from_deg", 0.0], ["law", law]],
            "metrics": {"law": law, "steady_error_m": 0.01 * speed, "max_tilt_deg": 5.0 + speed},
        }

    sweep.plot(
        tmp_path,
        ["wind.speed_m_s", "wind.from_deg", "law"],
        [row(v, law) for v in (0.0, 2.0, 4.0) for law in ("tracking", "paper")],
    )
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == ["max_tilt_deg_vs_wind_speed_m_s.png", "steady_error_m_vs_wind_speed_m_s.png"]


SMALL = """scenario = "paper_triangle"
repeats = 2
seed = 3
[grid]
law = ["tracking", "paper"]
"duration_s" = [4.0]
"""


@pytest.mark.flight
def test_a_sweep_flies_real_flights_resumes_and_refuses_a_changed_file(tmp_path):
    spec = _spec(tmp_path, SMALL)
    out = tmp_path / "out"
    s = sweep.run(spec, out, workers=2, quiet=True)
    assert s["flights"] == 4 and s["failed"] == 0
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert (
        len(rows) == 4 and {r["law"] for r in rows} == {"tracking", "paper"} and {r["seed"] for r in rows} == {"3", "4"}
    )
    for col in ("duration_s", "steady_error_m", "settle_time_s", "max_tilt_deg", "wall_s", "cpu_s", "error"):
        assert col in rows[0], col
    assert all(r["error"] == "" and float(r["cpu_s"]) > 0 for r in rows)
    flights = sorted((out / "flights").iterdir())
    assert len(flights) == 4 and all([p.name for p in f.iterdir()] == ["metrics.json"] for f in flights)
    assert (out / "summary.json").exists()
    assert not list(out.glob("plots/*_vs_duration_s.png"))  # held at one value: not an axis
    # a row is a standalone launch of the same scenario and seed: the same metrics
    row = next(r for r in rows if r["law"] == "paper" and r["seed"] == "4")
    alone = launch.run(law="paper", duration_s=4.0, seed=4, out=tmp_path / "alone", plots=False, rrd=False).metrics
    for k, v in alone.items():
        if k in row and k not in sweep.TIMING and k not in ("wall_s", "error") and v is not None:
            assert str(v) == row[k], k
    # resume: nothing flown again
    before = (out / "results.jsonl").read_text()
    s = sweep.run(spec, out, workers=2, quiet=True)
    assert s["flights"] == 4 and (out / "results.jsonl").read_text() == before
    # a changed sweep file aimed at the same folder is refused
    spec.write_text(SMALL.replace("repeats = 2", "repeats = 3"))
    with pytest.raises(sweep_spec.SweepError, match="holds another sweep"):
        sweep.run(spec, out, workers=1, quiet=True)
    assert not children_of(os.getpid())


FAILING_LAW = '''
from controllers.law import PositionLaw, ThrustCommand


class Breaks(PositionLaw):
    """Hovers, then fails at 1 s (a law that diverges)."""

    def update(self, inp):
        if inp.t > 1.0:
            raise RuntimeError("diverged")
        return ThrustCommand(self.airframe.mass_kg * self.airframe.g_m_s2, (0.0, 0.0, 1.0))
'''


@pytest.mark.flight
def test_a_failing_flight_is_a_row_with_its_error_not_the_end_of_the_sweep(tmp_path, monkeypatch):
    with _law_module(tmp_path, monkeypatch, "breaking", FAILING_LAW):
        spec = _spec(
            tmp_path, 'scenario = "paper_triangle"\n[grid]\nlaw = ["tracking", "breaking:Breaks"]\nduration_s = [3.0]\n'
        )
        s = sweep.run(spec, tmp_path / "out", workers=1, cpus_per_worker=1, quiet=True)
    assert s["flights"] == 2 and s["failed"] == 1
    with open(tmp_path / "out" / "results.csv") as fh:
        rows = {r["law"]: r for r in csv.DictReader(fh)}
    assert rows["tracking"]["error"] == ""
    assert "diverged" in rows["breaking:Breaks"]["error"] and "vehicle" in rows["breaking:Breaks"]["error"]
    assert s["errors"] == {rows["breaking:Breaks"]["error"]: 1}
    text = sweep.closing_lines(s, tmp_path / "out")
    assert text.startswith("2 flights, 1 failed, ") and f"  1 failed: {rows['breaking:Breaks']['error']}" in text
    # one worker on one CPU: its flights were pinned there, and the triangle flew as one pack
    first = sorted(os.sched_getaffinity(0))[0]
    jsonl = [json.loads(line) for line in (tmp_path / "out" / "results.jsonl").read_text().splitlines()]
    assert [r["cpus"] for r in jsonl] == [[first], [first]]
    assert rows["tracking"]["pack"] == "3"


WORKER_KILLING_LAW = '''
import os
import signal

from controllers.law import PositionLaw, ThrustCommand


def _dask_worker():
    """The nearest ancestor of this process that is a Dask worker (a multiprocessing spawn)."""
    pid = os.getppid()
    while pid > 1:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            if b"multiprocessing.spawn" in fh.read():
                return pid
        with open(f"/proc/{pid}/stat") as fh:
            pid = int(fh.read().rsplit(")", 1)[1].split()[1])
    return None


class KillsItsWorker(PositionLaw):
    """Hovers, and at 1 s kills the Dask worker flying it: a node that dies under a flight."""

    def update(self, inp):
        if inp.t > 1.0:
            worker = _dask_worker()
            if worker is not None:
                os.kill(worker, signal.SIGKILL)
        return ThrustCommand(self.airframe.mass_kg * self.airframe.g_m_s2, (0.0, 0.0, 1.0))
'''


@pytest.mark.flight
def test_a_flight_whose_worker_dies_is_a_row_and_the_sweep_goes_on(tmp_path, monkeypatch):
    import dask
    import distributed  # noqa: F401  its defaults join dask's config now, not inside the set below (undone with it)

    spec = _spec(
        tmp_path,
        'scenario = "paper_triangle"\n[grid]\nlaw = ["killer:KillsItsWorker", "tracking", "paper"]\n'
        "duration_s = [3.0]\n",
    )
    # Dask flies a dead worker's flight again on another, 3 times by default; here none. And one
    # flight on the worker at a time (the scheduler queues the rest: they are more than twice
    # its threads), so that only the flight that killed it is lost
    with (
        _law_module(tmp_path, monkeypatch, "killer", WORKER_KILLING_LAW),
        dask.config.set({"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0}),
    ):
        s = sweep.run(spec, tmp_path / "out", workers=1, cpus_per_worker=1, quiet=True)
    assert s["flights"] == 3 and s["failed"] == 1
    with open(tmp_path / "out" / "results.csv") as fh:
        rows = {r["law"]: r for r in csv.DictReader(fh)}
    assert rows["killer:KillsItsWorker"]["error"].startswith("KilledWorker: every worker that flew it died (1 try")
    assert rows["killer:KillsItsWorker"]["cpu_s"] == ""
    for law in ("tracking", "paper"):  # flown, one of them at least by the worker that replaced the dead one
        assert rows[law]["error"] == "" and float(rows[law]["steady_error_m"]) >= 0.0
    assert s["cpu_per_flight_s"] > 0.0  # the lost flight's unknown CPU is left out, not a NaN
    assert not children_of(os.getpid())  # the dead worker's fork server and nodes went with it


ONCE_KILLING_LAW = (
    WORKER_KILLING_LAW
    + '''

class KillsItsFirstWorker(KillsItsWorker):
    """Kills the worker flying it the first time only (a marker file says it did), then tracks."""

    MARKER = os.environ["KILL_MARKER"]

    def update(self, inp):
        if inp.vehicle == 1 and inp.t > 1.0 and not os.path.exists(self.MARKER):
            open(self.MARKER, "w").close()
            return super().update(inp)
        return ThrustCommand(self.airframe.mass_kg * self.airframe.g_m_s2, (0.0, 0.0, 1.0))
'''
)


@pytest.mark.flight
def test_a_dead_workers_flight_is_flown_again_on_another_with_daskss_defaults(tmp_path, monkeypatch):
    """With Dask's own allowed-failures (3), the flight whose worker died flies again on the
    worker that replaced it, and its row is a flight, not an error."""
    marker = tmp_path / "killed-once"
    monkeypatch.setenv("KILL_MARKER", str(marker))
    spec = _spec(
        tmp_path, 'scenario = "paper_triangle"\n[grid]\nlaw = ["killer_once:KillsItsFirstWorker"]\nduration_s = [3.0]\n'
    )
    with _law_module(tmp_path, monkeypatch, "killer_once", ONCE_KILLING_LAW):  # not "killer": imported already
        s = sweep.run(spec, tmp_path / "out", workers=1, cpus_per_worker=1, quiet=True)
    assert marker.exists()  # a worker did die under it
    assert s["flights"] == 1 and s["failed"] == 0
    (row,) = [json.loads(x) for x in (tmp_path / "out" / "results.jsonl").read_text().splitlines()]
    assert row["error"] == "" and row["metrics"]["flown_s"] == pytest.approx(3.0)
    assert not children_of(os.getpid())


def _one_fork_server_a_worker(jsonl: Path) -> None:
    """Each worker forked all its flights from one fork server, started once: Dask keeps
    analysis.sweep_worker, and its server, from one task to the next (a function of the
    command's own __main__ would come with fresh globals, and a new server, every flight)."""
    by_worker: dict = {}
    for line in jsonl.read_text().splitlines():
        row = json.loads(line)
        by_worker.setdefault(row["worker"], []).append(row)
    for worker, rows in by_worker.items():
        assert len({r["fork_server"]["pid"] for r in rows}) == 1, worker
        assert sorted(r["fork_server"]["flight"] for r in rows) == list(range(1, len(rows) + 1)), worker
        assert [r["fork_server"]["flight"] for r in rows if "warm_up_cpu_s" in r] == [1], worker


def _cluster(tmp_path, name):
    """A `dask scheduler` and a `dask worker` on loopback, as a user starts them: (address, procs)."""
    sched_file = tmp_path / f"{name}.json"
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(sched_file),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    ]
    give_up = time.monotonic() + 120  # a bound for a hung start, not a timing
    address = None
    while address is None:
        assert procs[0].poll() is None and time.monotonic() < give_up, "the scheduler did not start"
        try:
            address = json.loads(sched_file.read_text())["address"]
        except (OSError, ValueError, KeyError):
            time.sleep(0.05)
    procs.append(
        subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1", "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    )
    return address, procs


@pytest.mark.flight
def test_a_lost_scheduler_ends_the_sweep_with_its_rows_kept_and_another_cluster_resumes_it(tmp_path):
    spec = _spec(tmp_path, 'scenario = "paper_triangle"\nrepeats = 10\n[grid]\nduration_s = [2.0]\n')
    out = tmp_path / "out"
    address, procs = _cluster(tmp_path, "first")
    try:
        p = subprocess.Popen(
            [sys.executable, "-m", "analysis.sweep", str(spec), "--out", str(out), "--scheduler", address],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        procs.append(p)
        # one worker flies the ten flights one after another: after the first, nine are left
        give_up = time.monotonic() + 180
        while (
            p.poll() is None
            and time.monotonic() < give_up
            and not ((out / "results.jsonl").exists() and (out / "results.jsonl").read_text())
        ):
            time.sleep(0.05)
        assert p.poll() is None, p.communicate()
        procs[0].kill()  # the scheduler's host goes down
        _, err = p.communicate(timeout=120)
    finally:
        stop_sessions(procs, 30.0)
    assert p.returncode == 1, err
    assert "error: the cluster lost flight" in err and "the same command goes on from there" in err
    assert "Traceback" not in err
    finished = (out / "results.jsonl").read_text().count("\n")
    with open(out / "results.csv") as fh:
        assert 1 <= len(list(csv.DictReader(fh))) == finished < 10
    address, procs = _cluster(tmp_path, "second")
    try:
        res = subprocess.run(
            [sys.executable, "-m", "analysis.sweep", str(spec), "--out", str(out), "--scheduler", address],
            capture_output=True,
            text=True,
            timeout=300,
        )
    finally:
        stop_sessions(procs, 30.0)
    assert res.returncode == 0, res.stderr
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 10 and len({r["seed"] for r in rows}) == 10 and all(r["error"] == "" for r in rows)
    _one_fork_server_a_worker(out / "results.jsonl")  # the first cluster's worker, and the second's
    assert not children_of(os.getpid())


def test_a_flight_the_cluster_could_not_fly_is_a_row_that_says_why():
    from types import SimpleNamespace

    from distributed import KilledWorker

    task = {"key": "k1", "values": [["law", "paper"]], "seed": 3}
    row = sweep.lost_row(task, KilledWorker("flight-k1", SimpleNamespace(address="tcp://10.0.0.2:4000"), 3))
    assert row["error"] == "KilledWorker: every worker that flew it died (4 tries, the last tcp://10.0.0.2:4000)"
    assert (row["key"], row["values"], row["seed"], row["worker"]) == (
        "k1",
        [["law", "paper"]],
        3,
        "tcp://10.0.0.2:4000",
    )
    assert row["wall_s"] is None and row["cpu_s"] is None and row["metrics"] == {}
    assert (
        sweep.lost_row(task, TypeError("cannot pickle 'socket' object"))["error"]
        == "TypeError: cannot pickle 'socket' object"
    )


def test_the_closing_lines_name_the_most_common_failures():
    s = {
        "flights": 10,
        "failed": 6,
        "cpu_per_flight_s": 1.04,
        "wall_per_flight_s": 1.5,
        "errors": {"law 'x' failed": 3, "node died": 1, "timeout": 1, "another": 1},
    }
    text = sweep.closing_lines(s, Path("out"))
    assert text.splitlines() == [
        f"10 flights, 6 failed, 1.04 s of CPU and 1.5 s a flight -> {Path('out') / 'results.csv'}",
        "  3 failed: law 'x' failed",
        "  1 failed: node died",
        "  1 failed: timeout",
        "  ... and 1 other errors (results.csv: error)",
    ]
    assert (
        sweep.closing_lines(
            {"flights": 0, "failed": 0, "cpu_per_flight_s": None, "wall_per_flight_s": None, "errors": {}}, Path("out")
        )
        == f"0 flights, 0 failed -> {Path('out') / 'results.csv'}"
    )


def test_workers_and_cpus_that_cannot_be_placed_are_refused_before_anything_flies(tmp_path, capsys):
    spec = _spec(tmp_path, 'scenario = "paper_triangle"\n')
    n = len(os.sched_getaffinity(0))
    with pytest.raises(sweep_spec.SweepError, match=f"need {2 * n} CPUs; this process may use {n}"):
        sweep.run(spec, tmp_path / "a", workers=2, cpus_per_worker=n, quiet=True)
    with pytest.raises(sweep_spec.SweepError, match=f"1 worker x {n + 1} CPUs each need {n + 1} CPUs"):
        sweep.run(spec, tmp_path / "a", cpus_per_worker=n + 1, quiet=True)  # not even one worker fits
    assert sweep._placement(None, n, None) == (1, n, sorted(os.sched_getaffinity(0)))  # as many as fit
    with pytest.raises(sweep_spec.SweepError, match="for the local cluster"):
        sweep.run(spec, tmp_path / "b", workers=2, scheduler="tcp://127.0.0.1:1", quiet=True)
    assert sweep.main([str(spec), "--out", str(tmp_path / "c"), "--cpus-per-worker", "0"]) == 2
    assert "--cpus-per-worker must be 1 or more, got 0" in capsys.readouterr().err
    assert not any((tmp_path / d).exists() for d in "abc")
    (tmp_path / "a-file").write_text("")
    with pytest.raises(sweep_spec.SweepError, match="a file of that name is in the way"):
        sweep.run(spec, tmp_path / "a-file", quiet=True)
    # more workers than CPUs may be asked for, and the sweep says what it means
    over = sweep._placement(n + 1, None, None)
    assert over[:2] == (n + 1, 1) and f"{n + 1} workers on {n} CPU" in sweep._shared_cpus_note(over)
    assert sweep._shared_cpus_note(sweep._placement(None, None, None)) is None
    assert sweep._shared_cpus_note(None) is None  # a cluster's own workers


@pytest.mark.flight
def test_ctrl_c_stops_the_sweep_leaves_no_process_and_keeps_the_finished_rows(tmp_path):
    # 40 flights of 8 s: after the second one ends, about ten seconds of flying are left on two
    # workers, so the signal comes while flights are under way even if this test process
    # stalls for a while (a flight's CPU is about 0.4 s: the window is set in flights, not s)
    spec = _spec(tmp_path, 'scenario = "paper_triangle"\nrepeats = 40\n[grid]\nduration_s = [8.0]\n')
    out = tmp_path / "out"
    # Ctrl-C as at a terminal: a test run started in the background (a non-interactive shell's
    # `&`) hands its children SIGINT ignored, which the sweep, as any program, then keeps
    at_terminal = (
        "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "sys.argv[0] = 'analysis.sweep'; runpy.run_module('analysis.sweep', run_name='__main__', alter_sys=True)"
    )
    p = subprocess.Popen(
        [sys.executable, "-c", at_terminal, str(spec), "--out", str(out), "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and p.poll() is None:
            if (out / "results.jsonl").exists() and (out / "results.jsonl").read_text().count("\n") >= 2:
                break
            time.sleep(0.1)
        assert p.poll() is None, p.communicate()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    finished = (out / "results.jsonl").read_text().count("\n")
    assert p.returncode == 130 and "stopped" in err, (p.returncode, finished, err[-3000:])
    with open(out / "results.csv") as fh:
        assert 2 <= len(list(csv.DictReader(fh))) == finished < 40
    assert not children_of(os.getpid())  # the workers and every flight's nodes are gone
    _one_fork_server_a_worker(out / "results.jsonl")
    # and it resumes from there
    s = sweep.run(spec, out, workers=2, quiet=True)
    assert s["flights"] == 40 and s["failed"] == 0


@pytest.mark.flight
def test_the_guides_slurm_recipe_flies_a_sweep_through_dask_jobqueues_local_backend(tmp_path):
    """docs/sweeps.md's SLURMCluster block, as it stands there, with dask-jobqueue's local job
    backend in SLURM's place (its job scripts run as local processes), on loopback."""
    guide = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    block = guide.split("On a batch cluster", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    assert "SLURMCluster(cores=2, processes=2" in block and "scheduler=cluster.scheduler_address" in block
    spec = _spec(tmp_path, 'scenario = "paper_triangle"\nrepeats = 3\n[grid]\nduration_s = [2.0]\n')
    code = (
        block.replace(
            "from dask_jobqueue import SLURMCluster", "from dask_jobqueue.local import LocalCluster as SLURMCluster"
        )
        .replace(
            "SLURMCluster(cores=",
            "SLURMCluster(interface='lo', scheduler_options={'dashboard_address': '127.0.0.1:0'}, cores=",
        )
        .replace('"runs/sweeps/wind_study.toml"', repr(str(spec)))
        .replace('"out/"', repr(str(tmp_path / "out")))
    )
    code += "\nprint('SUMMARY', summary['flights'], summary['failed'])\n"
    res = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=Path(__file__).resolve().parents[1],
        start_new_session=True,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert "SUMMARY 3 0" in res.stdout
    rows = [json.loads(x) for x in (tmp_path / "out" / "results.jsonl").read_text().splitlines()]
    assert len(rows) == 3 and all(r["error"] == "" for r in rows)
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in rows)
    assert not children_of(os.getpid())
