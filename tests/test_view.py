"""flight.rrd: the flight as a Rerun recording, read back with Rerun's own API; the viewer served."""

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from aircraft import model as aircraft_model
from bridge import trajectory
from sil import launch, recording
from sil import scenario as scenario_mod

ROOT = Path(__file__).resolve().parents[1]
import rerun.chunk as rerun_chunk  # noqa: E402  (the view extra, part of the test extra)


def _read(path: Path, contents: str):
    store = rerun_chunk.RrdReader(str(path)).stream().collect()
    return store.reader(index=recording.TIMELINE, contents=contents).to_pandas()


def _seconds(col) -> np.ndarray:
    return np.array([x.total_seconds() for x in col])


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A short flight with events: the GNSS-outage scenario, 8 s (the outage starts at 6 s)."""
    out = tmp_path_factory.mktemp("view") / "run"
    sc = scenario_mod.with_overrides(scenario_mod.load("gnss_outage"), duration_s=8.0)
    res = launch.run(scenario=sc, out=out, plots=False)
    assert res.returncode == 0, res.error
    return out, res.metrics


def test_every_vehicle_is_where_trajectory_csv_says_at_every_time(flown):
    out, m = flown
    assert m["recording"] == "flight.rrd" and (out / "flight.rrd").is_file()
    traj = trajectory.read(out / "trajectory.csv")
    df = _read(out / "flight.rrd", "/world/vehicles/**")
    t = _seconds(df["sim_time"])
    for v in (1, 2, 3):
        col = f"/world/vehicles/{v}:Transform3D:translation"
        logged = {round(float(tt), 6): x[0] for tt, x in zip(t, df[col], strict=True) if x is not None}
        sel = traj["vehicle"] == v
        assert len(logged) == int(sel.sum())  # every period
        for tt, x, y, z in zip(traj["t_s"][sel], traj["x_east_m"][sel], traj["y_north_m"][sel], traj["z_up_m"][sel],
                               strict=True):  # fmt: skip
            assert np.allclose(logged[round(float(tt), 6)], (x, y, z), atol=1e-3)
        quat = [q for q in df[f"/world/vehicles/{v}:Transform3D:quaternion"] if q is not None]
        assert len(quat) == len(logged) and np.allclose(np.linalg.norm(np.array([q[0] for q in quat]), axis=1), 1.0)


def test_slots_links_estimates_and_events_are_recorded(flown):
    out, m = flown
    world = _read(out / "flight.rrd", "/world/**")
    names = set(world.columns)
    for v in (1, 2, 3):
        assert f"/world/slots/{v}:Points3D:positions" in names
        assert f"/world/slot_lines/{v}:LineStrips3D:strips" in names
        assert f"/world/estimates/{v}:Points3D:positions" in names  # rtk: the vehicles' estimates
    strips = [s for s in world["/world/links:LineStrips3D:strips"] if s is not None]
    assert strips and all(len(s) == 2 for s in strips)  # the star: leader -> 2 and leader -> 3, each period
    events = _read(out / "flight.rrd", "/events")
    texts = [t for col in events.columns if col.endswith("TextLog:text") for t in events[col] if t is not None]
    flat = " | ".join(str(x) for t in texts for x in (t if isinstance(t, (list, np.ndarray)) else [t]))
    assert len(flat.split(" | ")) == len(m["events"])  # the events of one time share a line
    assert "V2 gnss_outage: duration_s 5.0" in flat


def test_each_rotors_thrust_is_plotted(flown):
    out, _ = flown
    traj = trajectory.read(out / "trajectory.csv")
    model = aircraft_model.load(scenario_mod.load(out / "scenario.toml").airframe(2))
    df = _read(out / "flight.rrd", "/plots/rotor_thrust_n/2")
    rows = [np.asarray(x) for x in df["/plots/rotor_thrust_n/2:Scalars:scalars"] if x is not None]
    sel = traj["vehicle"] == 2
    assert len(rows) == int(sel.sum()) and all(len(r) == len(model.rotors) for r in rows)
    np.testing.assert_allclose(
        rows[-1], [model.kf_n * traj[f"T{n}"][sel][-1] for n in range(1, len(model.rotors) + 1)], rtol=1e-6
    )


def test_a_run_folder_without_a_recording_is_converted(flown, tmp_path):
    out, _ = flown
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ("trajectory.csv", "scenario.toml", "metrics.json"):
        (copy / name).write_bytes((out / name).read_bytes())
    from analysis import view

    path = view.recording_of(copy)
    assert path == copy / "flight.rrd"
    a = _read(path, "/world/vehicles/**")
    b = _read(out / "flight.rrd", "/world/vehicles/**")
    assert a.shape == b.shape


def test_no_rrd_writes_none(tmp_path):
    res = launch.run(duration_s=0.5, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0 and res.metrics["recording"] is None
    assert not (tmp_path / "run" / "flight.rrd").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_web_viewer_is_served_on_loopback_and_stops(flown):
    out, _ = flown
    web, grpc = _free_port(), _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "analysis.view", str(out), "--web", "--web-port", str(web), "--grpc-port", str(grpc)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    try:
        line = proc.stdout.readline()
        assert re.match(rf"viewer: http://127\.0\.0\.1:{web}/\?url=rerun%2Bhttp%3A%2F%2F127\.0\.0\.1%3A{grpc}", line)
        page = None
        for _ in range(240):  # up to a minute: a stalled machine is slow to start the server, not wrong
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=5) as r:
                    page = r.read().decode("utf-8", "replace")
                    break
            except OSError:
                time.sleep(0.25)
        assert page is not None and "<html" in page.lower()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(30)
        proc.stdout.close()
    try:
        os.killpg(proc.pid, 0)
        left = True
    except ProcessLookupError:
        left = False
    assert not left, "the viewer's server outlived analysis.view"


def test_the_metrics_say_how_to_get_the_view_without_rerun(tmp_path, monkeypatch):
    def unavailable():
        raise recording.RecordingUnavailable(f"no {recording.FILE}: the view needs rerun-sdk: {recording.INSTALL_HINT}")

    monkeypatch.setattr(recording, "_rerun", unavailable)
    res = launch.run(duration_s=0.5, out=tmp_path / "run", plots=False)
    assert res.returncode == 0
    assert "pip install" in res.metrics["recording"]
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["recording"] == res.metrics["recording"]


def test_each_links_loss_is_plotted_over_time(tmp_path):
    out = tmp_path / "run"
    res = launch.run(duration_s=3.0, link_loss=0.3, seed=4, out=out, plots=False, tlog=False)
    assert res.returncode == 0, res.error
    sc = scenario_mod.load(out / "scenario.toml")
    loss = recording.link_loss(res.metrics, sc.control_rate_hz)
    assert set(loss) == {"leader->vehicle2", "leader->vehicle3"}
    for name, (t, share) in loss.items():
        link = next(x for x in res.metrics["links"] if x["link"] == name)
        per_second = np.bincount(np.arange(link["sent"]) // 90)  # samples sent in each second
        assert np.allclose(t, np.arange(1, len(per_second) + 1))
        # the shares add up to what the link lost in all: the network's loss and the faults'
        assert round(float(np.sum(share * per_second))) == link["lost"] + link["injected_loss"] > 0
        path = f"/plots/link_loss/{recording.entity_of_link(name)}"
        df = _read(out / "flight.rrd", path)
        logged = [float(np.asarray(x).ravel()[0]) for x in df[f"{path}:Scalars:scalars"] if x is not None]
        np.testing.assert_allclose(logged, share)


def test_the_recordings_child_refuses_pandas_and_rerun_writes_without_it(tmp_path):
    # sil/launch.py writes the recording in a child that refuses pandas, which pyarrow would
    # import (where installed) on its first conversion of a list: the recording needs none
    code = (
        "import sys; from sil import launch; sys.meta_path.insert(0, launch._NoPandas()); "
        "import pyarrow as pa, rerun as rr; print(len(pa.array([1, 2])), 'pandas' in sys.modules); "
        "rec = rr.RecordingStream('t'); rec.save(sys.argv[1]); "
        "rec.log('/world', rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True); rec.disconnect(); "
        "import importlib; importlib.import_module('pandas')"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "t.rrd")], capture_output=True, text=True, timeout=120
    )
    assert out.stdout.split() == ["2", "False"], out.stdout + out.stderr
    assert "ModuleNotFoundError: No module named 'pandas'" in out.stderr
    assert (tmp_path / "t.rrd").stat().st_size > 0
