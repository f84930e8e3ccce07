"""A run folder's figures for a small fleet and a large one: every vehicle named in a small
fleet; a large one drawn without overflowing its legends (a warning is an error here), and
Fig. 6 for the leader and the followers furthest from their slots."""

import numpy as np
import pytest
from PIL import Image

from sil import plots


def _trajectory(vehicles: int, frames: int = 30) -> dict:
    """A synthetic trajectory.csv: vehicle v flies east at 1 m/s, v m north of the leader, and
    ends (v % 7) cm from its slot."""
    t = np.repeat(np.arange(frames) / 10.0, vehicles)
    v = np.tile(np.arange(1, vehicles + 1, dtype=float), frames)
    err = np.where(v == 1, 0.0, 0.01 * (v % 7)) * (1.0 + t)
    x, y, z = t * 1.0, v - 1.0, np.full_like(t, 2.0)
    return {
        "t_s": t,
        "vehicle": v,
        "x_east_m": x,
        "y_north_m": y,
        "z_up_m": z,
        "xd_east_m": x,
        "yd_north_m": y,
        "zd_up_m": z,
        "slot_error_m": err,
    }


def test_a_small_fleet_shows_every_vehicle():
    assert plots.shown_vehicles(_trajectory(3)) == [1, 2, 3]
    assert plots.shown_vehicles(_trajectory(6)) == [1, 2, 3, 4, 5, 6]


def test_a_large_fleet_shows_the_leader_and_the_followers_furthest_from_their_slots():
    # v % 7 == 6 for 6, 13, 20, 27, 34: the five largest final errors of 40 followers
    assert plots.shown_vehicles(_trajectory(40)) == [1, 6, 13, 20, 27, 34]


def test_the_figures_of_a_large_fleet_fit(tmp_path):
    traj = _trajectory(100)
    plots.time_response(traj, tmp_path / "time_response.png")
    plots.xy(traj, tmp_path / "xy.png")
    plots.slot_errors(traj, tmp_path / "formation_error.png", band_m=0.05)
    with Image.open(tmp_path / "time_response.png") as im:
        assert im.width < 3000  # six columns, not a hundred
    for name in ("xy.png", "formation_error.png"):
        assert (tmp_path / name).stat().st_size > 10_000


@pytest.mark.flight
def test_a_finished_run_folder_is_redrawn_from_the_command_line(tmp_path):
    import subprocess
    import sys

    from sil import launch

    res = launch.run(duration_s=2.0, out=tmp_path / "run", plots=False, rrd=False, tlog=False)
    assert res.returncode == 0 and not list((tmp_path / "run").glob("*.png"))
    done = subprocess.run(
        [sys.executable, "-m", "analysis.plots", str(tmp_path / "run")], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    for name in ("time_response.png", "xy.png", "formation_error.png"):
        assert (tmp_path / "run" / name).stat().st_size > 1000 and name in done.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "analysis.plots", str(tmp_path)], capture_output=True, text=True, timeout=300
    )
    assert bad.returncode == 2 and "is not a run folder: it has no trajectory.csv" in bad.stderr


@pytest.mark.flight
def test_the_launcher_draws_the_figures_aside_as_they_are_redrawn_from_the_file(tmp_path):
    """The launcher draws the figures in children (sil/aside.py) from the trajectory's columns
    in memory: the same PNG bytes as drawn again from the run folder's trajectory.csv."""
    from sil import launch

    res = launch.run(duration_s=2.0, out=tmp_path / "run", rrd=False, tlog=False)
    assert res.returncode == 0, res.error
    first = {
        name: (tmp_path / "run" / name).read_bytes() for name in ("time_response.png", "xy.png", "formation_error.png")
    }
    plots.redraw(tmp_path / "run")
    for name, data in first.items():
        assert (tmp_path / "run" / name).read_bytes() == data, name
    assert not (tmp_path / "run" / "estimate_xy.png").exists()  # no sensors: no estimates to draw


@pytest.mark.flight
@pytest.mark.parametrize("forks", [True, False], ids=["in children", "in the launcher"])
def test_a_figure_that_fails_names_itself_and_the_rest_of_the_run_folder_is_written(tmp_path, monkeypatch, forks):
    """Drawn in children, or by the launcher itself where it cannot fork (other threads run:
    a Dask worker), a figure that fails is an AsideError naming it, and metrics.json and the
    other figures are written."""
    from sil import aside, launch

    def broken(*args, **kwargs):
        raise ValueError("no column yd_north_m")

    monkeypatch.setattr(plots, "xy", broken)  # forked children have it too
    if not forks:
        monkeypatch.setattr(aside, "can_fork", lambda: False)
    with pytest.raises(aside.AsideError, match=r"^drawing xy.png, .* failed: ValueError: no column yd_north_m"):
        launch.run(duration_s=2.0, out=tmp_path / "run", rrd=False, tlog=False)
    assert (tmp_path / "run" / "metrics.json").exists() and (tmp_path / "run" / "time_response.png").exists()
    from tests.test_flights import _no_children

    _no_children()
