"""Paths and shapes plug in as laws do: by registered name, by module:Class, or by entry
point; the guide's own path and shape fly from outside the repository."""

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from bridge import trajectory
from controllers import paths, shapes
from controllers.paths import PathPoint
from sil import scenario as scenario_mod

ROOT = Path(__file__).resolve().parent.parent
GUIDE = ROOT / "docs" / "scenarios.md"


def _section(title: str) -> tuple[str, str, str, str, str]:
    """(module file name, python code, scenario file name, toml, command) of a guide section."""
    text = GUIDE.read_text().split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]
    module = re.search(r"`~/mylab/(\w+\.py)`", text).group(1)
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    toml_name = re.search(r"`(\w+\.toml)`:", text).group(1)
    toml = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    command = re.search(r"`(PYTHONPATH=~/mylab python -m bridge\.launch [^`]*)`", text).group(1)
    return module, code, toml_name, toml, command


def _fly_guide(tmp_path, title: str):
    module, code, toml_name, toml, command = _section(title)
    lab = tmp_path / "mylab"
    lab.mkdir()
    (lab / module).write_text(code)
    (tmp_path / toml_name).write_text(toml)
    assert f"--scenario {toml_name}" in command
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(lab), os.environ.get("PYTHONPATH", "")]))
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--scenario",
            toml_name,
            "--out",
            "run",
            "--no-plots",
            "--no-rrd",
            "--check",
        ],
        capture_output=True,
        text=True,
        timeout=240,
        env=env,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    run = tmp_path / "run"
    return run, json.loads((run / "metrics.json").read_text()), trajectory.read(run / "trajectory.csv")


def _last(traj, vehicle: int, column: str) -> float:
    return float(traj[column][traj["vehicle"] == vehicle][-1])


@pytest.mark.flight
def test_the_guides_own_path_flies_from_outside_the_repository(tmp_path):
    run, m, traj = _fly_guide(tmp_path, "Write your own path")
    assert 'path = "mypaths:Helix"' in (run / "scenario.toml").read_text()
    start = traj["x_east_m"][traj["vehicle"] == 1][0], traj["y_north_m"][traj["vehicle"] == 1][0]
    centre = (start[0], start[1] + 6.0)
    r = math.hypot(_last(traj, 1, "x_east_m") - centre[0], _last(traj, 1, "y_north_m") - centre[1])
    assert r == pytest.approx(6.0, abs=0.3)  # it circled
    assert _last(traj, 1, "z_up_m") == pytest.approx(2.0 + 0.05 * 20.0, abs=0.2)  # and climbed
    assert _last(traj, 1, "x_east_m") != pytest.approx(start[0], abs=1.0)  # away from where it began
    assert m["steady_error_m"] < 0.3 and m["max_tilt_deg"] <= 30.0


@pytest.mark.flight
def test_the_guides_own_shape_flies_from_outside_the_repository(tmp_path):
    run, m, traj = _fly_guide(tmp_path, "Write your own shape")
    text = (run / "scenario.toml").read_text()
    assert 'shape = "myshapes:Echelon"' in text and "spacing_m = 3.0" in text and "angle_deg = 40.0" in text
    a = math.radians(40.0)
    step = (-3.0 * math.cos(a), -3.0 * math.sin(a))
    for i in (2, 3):
        dx = _last(traj, i, "x_east_m") - _last(traj, 1, "x_east_m")
        dy = _last(traj, i, "y_north_m") - _last(traj, 1, "y_north_m")
        assert (dx, dy) == pytest.approx(((i - 1) * step[0], (i - 1) * step[1]), abs=0.15)
    assert m["steady_error_m"] < 0.05


# --- found and checked the way laws are ---------------------------------------------------------


class Still:
    """A path at rest where the leader starts, 2 m up."""

    def __init__(self, start, altitude_m=2.0):
        self.r = (start[0], start[1], altitude_m)

    def sample(self, t):
        return PathPoint(self.r, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)


class Spin(Still):
    """Too tight: a 0.5 m circle at 3 m/s (18 m/s^2)."""

    def sample(self, t):
        w = 6.0
        return PathPoint(
            (0.5 * math.cos(w * t), 0.5 * math.sin(w * t), 2.0),
            (-3.0 * math.sin(w * t), 3.0 * math.cos(w * t), 0.0),
            (-18.0 * math.cos(w * t), -18.0 * math.sin(w * t), 0.0),
            0.0,
        )


class Broken(Still):
    def sample(self, t):
        return PathPoint(self.r, (float("nan"), 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)


class Pair:
    """Every follower 3 m behind the leader: they collide."""

    def slots(self, n):
        return [(0.0, 0.0, 0.0)] + [(-3.0, 0.0, 0.0)] * (n - 1)


class Offset:
    def slots(self, n):
        return [(1.0, 0.0, 0.0)] + [(-3.0 * i, 0.0, 0.0) for i in range(1, n)]


class Wide:
    """A row abreast, spread_m apart (its own key), eta_m ignored."""

    def __init__(self, spread_m, gamma_m=1.5):
        self.spread = spread_m

    def slots(self, n):
        return [(0.0, i * self.spread, 0.0) for i in range(n)]


HERE = __name__  # this module: already imported, so module:Class finds its classes


def test_a_path_by_module_and_class_is_checked_before_flight():
    sc = scenario_mod.from_dict({"leader": {"path": f"{HERE}:Still", "altitude_m": 3.0}})
    assert sc.formation_model.leader(5.0).r[2] == 3.0
    assert paths.nominal_speed(sc.formation_model.path) == 0.0
    with pytest.raises(scenario_mod.ScenarioError, match=r"needs 18\.00 m/s\^2 of horizontal acceleration"):
        scenario_mod.from_dict({"leader": {"path": f"{HERE}:Spin"}})
    with pytest.raises(scenario_mod.ScenarioError, match=r"sample\(0\) is not a PathPoint of finite numbers"):
        scenario_mod.from_dict({"leader": {"path": f"{HERE}:Broken"}})
    with pytest.raises(
        scenario_mod.ScenarioError,
        match=f"unknown key 'radius_m' for path = \"{re.escape(HERE)}:Still\" "
        r"\(accepted: altitude_m, path\)",
    ):
        scenario_mod.from_dict({"leader": {"path": f"{HERE}:Still", "radius_m": 2.0}})
    with pytest.raises(scenario_mod.ScenarioError, match=f"no class 'Nope' in the module '{re.escape(HERE)}'"):
        scenario_mod.from_dict({"leader": {"path": f"{HERE}:Nope"}})
    with pytest.raises(scenario_mod.ScenarioError, match="is not a path: Pair has no sample"):
        scenario_mod.from_dict({"leader": {"path": f"{HERE}:Pair"}})


def test_a_shape_by_module_and_class_is_checked_before_flight():
    sc = scenario_mod.from_dict({"formation": {"shape": f"{HERE}:Wide", "spread_m": 2.0}})
    assert sc.formation_model.slots == ((0.0, 0.0, 0.0), (0.0, 2.0, 0.0), (0.0, 4.0, 0.0))
    assert sc.to_dict()["formation"]["spread_m"] == 2.0
    assert scenario_mod.from_dict(sc.to_dict()) == sc  # a run folder's scenario.toml reads back the same
    with pytest.raises(scenario_mod.ScenarioError, match="needs 'spread_m'"):
        scenario_mod.from_dict({"formation": {"shape": f"{HERE}:Wide"}})
    with pytest.raises(scenario_mod.ScenarioError, match="unknown key 'spreadm'"):
        scenario_mod.from_dict({"formation": {"shape": f"{HERE}:Wide", "spreadm": 2.0}})
    with pytest.raises(scenario_mod.ScenarioError, match="the slots of vehicles 2 and 3 are 0.00 m apart"):
        scenario_mod.from_dict({"formation": {"shape": f"{HERE}:Pair"}})
    with pytest.raises(scenario_mod.ScenarioError, match=r"vehicle 1's slot must be \(0, 0, 0\)"):
        scenario_mod.from_dict({"formation": {"shape": f"{HERE}:Offset"}})
    with pytest.raises(
        scenario_mod.ScenarioError,
        match="shape must be one of v, line, column, diamond, ring, grid, custom, or module:Class; got 'blob'",
    ):
        scenario_mod.from_dict({"formation": {"shape": "blob"}})


def test_an_event_changes_to_a_plug_in_shape_and_back():
    sc = scenario_mod.from_dict(
        {
            "events": [
                {"at_s": 5.0, "formation": {"shape": f"{HERE}:Wide", "spread_m": 2.5}},
                {"at_s": 10.0, "formation": {"shape": "column"}},
            ]
        }
    )
    f = sc.formation_model
    assert f.slot(3, 8.0)[0] == pytest.approx((0.0, 5.0, 0.0))
    assert f.slot(3, 14.0)[0] == pytest.approx((-5.2, 0.0, 0.0))


def test_register_names_a_path_and_a_shape_for_this_process():
    paths.PATHS.register("still_for_test", Still)
    shapes.SHAPE_REGISTRY.register("wide_for_test", Wide)
    try:
        assert "still_for_test" in paths.PATHS.names() and "wide_for_test" in shapes.SHAPE_REGISTRY.names()
        sc = scenario_mod.from_dict(
            {"leader": {"path": "still_for_test"}, "formation": {"shape": "wide_for_test", "spread_m": 2.0}}
        )
        assert sc.formation_model.desired(2, 3.0) == pytest.approx((0.0, 2.0, 2.0))
    finally:
        paths.PATHS.unregister("still_for_test")
        shapes.SHAPE_REGISTRY.unregister("wide_for_test")


def test_installed_packages_declare_paths_and_shapes_by_entry_point(tmp_path):
    site = tmp_path / "site"
    (site / "mylab_geo").mkdir(parents=True)
    (site / "mylab_geo" / "__init__.py").write_text(
        textwrap.dedent("""
        from controllers.paths import PathPoint

        class Still:
            def __init__(self, start, altitude_m=2.0):
                self.r = (start[0], start[1], altitude_m)

            def sample(self, t):
                return PathPoint(self.r, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)

        class Abreast:
            def __init__(self, gamma_m=1.5):
                self.g = gamma_m

            def slots(self, n):
                return [(0.0, i * self.g, 0.0) for i in range(n)]
    """)
    )
    dist = site / "mylab_geo-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mylab-geo\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[formation_sil.paths]\nstill = mylab_geo:Still\n\n[formation_sil.shapes]\nabreast = mylab_geo:Abreast\n"
    )
    code = textwrap.dedent("""
        from sil import scenario
        from controllers import paths, shapes
        sc = scenario.from_dict({"leader": {"path": "still", "altitude_m": 4.0},
                                 "formation": {"shape": "abreast", "gamma_m": 2.0}})
        print(paths.PATHS.names(), shapes.SHAPE_REGISTRY.names(), sc.formation_model.desired(3, 1.0))
    """)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]))
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env, cwd=tmp_path
    )
    assert res.returncode == 0, res.stderr
    assert "'still')" in res.stdout and "'abreast')" in res.stdout and "(0.0, 4.0, 4.0)" in res.stdout


def test_the_project_shapes_are_the_same_slots_as_written():
    assert shapes.slots("v", 5, 2.6, 1.5) == (
        (0.0, 0.0, 0.0),
        (-2.6, -1.5, 0.0),
        (-2.6, 1.5, 0.0),
        (-5.2, -3.0, 0.0),
        (-5.2, 3.0, 0.0),
    )
    ring = np.array(shapes.slots("ring", 5, 2.0, 1.0))
    assert ring[1] == pytest.approx((-2.0, 0.0, 0.0)) and len(ring) == 5


# --- laws get the formation ---------------------------------------------------------------------


def test_law_input_slots_are_every_vehicles_reference_the_rotation_included():
    sc = scenario_mod.from_dict(
        {
            "vehicles": 4,
            "formation": {"frame": "leader"},
            "leader": {"path": "circle", "center_m": [0.0, 10.0, 2.0], "radius_m": 10.0, "speed_m_s": 1.0},
        }
    )
    from controllers.formation import Slots

    f = sc.formation_model
    t = 7.0
    slots = Slots(f, t)
    assert sorted(slots) == [1, 2, 3, 4] and len(slots) == 4
    p = f.leader(t)
    assert slots[1].r == pytest.approx(p.r) and slots[1].v == pytest.approx(p.v) and slots[1].yaw == p.yaw
    for i in (2, 3, 4):
        assert slots[i].r == pytest.approx(f.desired(i, t))
        # the velocity is the derivative of the slot's position (the rotation's rate included)
        h = 1e-5
        dr = [(a - b) / (2 * h) for a, b in zip(f.desired(i, t + h), f.desired(i, t - h), strict=True)]
        assert slots[i].v == pytest.approx(dr, abs=1e-5)
    with pytest.raises(KeyError):
        slots[5]


def test_a_law_is_given_the_slots_in_flight():
    from controllers.law import Acceleration, VehicleState
    from controllers.step import VehicleStep

    seen = []

    class Peek:
        def __init__(self, params, airframe):
            pass

        def update(self, inp):
            seen.append((inp.vehicle, dict(inp.slots)))
            return Acceleration((0.0, 0.0, 0.0))

    from controllers import registry

    registry.register_law("peek_for_test", Peek)
    try:
        sc = scenario_mod.from_dict({"law": "peek_for_test"})
        step = VehicleStep(2, sc)
        step.update(
            0.0, VehicleState(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ((1, 0, 0), (0, 1, 0), (0, 0, 1)), (0.0, 0.0, 0.0))
        )
    finally:
        registry.LAWS.unregister("peek_for_test")
    vehicle, slots = seen[0]
    assert vehicle == 2 and set(slots) == {1, 2, 3}
    assert slots[2].r == pytest.approx(sc.formation_model.desired(2, 0.0))


def test_a_cut_link_must_be_one_the_topology_has():
    sc = scenario_mod.from_dict({"topology": {"kind": "mesh"}, "links": {"cut": [[1, 3], [2, 3, 5.0, 9.0]]}})
    assert sc.links_cut == ((1, 3, 0.0, math.inf), (2, 3, 5.0, 9.0))
    assert sc.link_faults(1, 3).outages_s == ((0.0, math.inf),) and sc.link_faults(1, 2) == sc.leader_link
    assert sc.link_cut(2, 3, 6.0) and not sc.link_cut(2, 3, 9.0) and not sc.link_cut(3, 2, 6.0)
    assert scenario_mod.from_dict(sc.to_dict()) == sc
    with pytest.raises(scenario_mod.ScenarioError, match="vehicle 3 does not hear vehicle 2 in this star of 3"):
        scenario_mod.from_dict({"links": {"cut": [[2, 3]]}})
    with pytest.raises(scenario_mod.ScenarioError, match=r"cut\[0\] needs start_s < end_s"):
        scenario_mod.from_dict({"links": {"cut": [[1, 3, 5.0, 5.0]]}})
