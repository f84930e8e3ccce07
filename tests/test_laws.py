"""Position laws: the interface, the registry (names, module:Class, entry points), their
errors, runtime failures, and the invariant that the paper's three laws fly as before."""

import gzip
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from aircraft import model as aircraft_model
from analysis import reference
from bridge import trajectory
from controllers import registry
from controllers.law import Airframe, LawInput, LawParamError, PositionLaw, Reference, VehicleState, check_params
from sil import launch
from sil import scenario as scenario_mod
from tests.conftest import children_of

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
X8 = Airframe.from_model(aircraft_model.load("gyro200_x8"))


def _env(*paths):
    return dict(os.environ, PYTHONPATH=os.pathsep.join([*map(str, paths), os.environ.get("PYTHONPATH", "")]))


def _launch(tmp_path, *args, env=None, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "bridge.launch", "--out", str(tmp_path / "run"), "--no-plots", "--no-rrd", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=ROOT,
    )


# --- the invariant: the paper's laws fly to the last digit as before the interface ---------


@pytest.mark.flight
@pytest.mark.parametrize("law", ["tracking", "paper", "integral"])
def test_the_paper_triangle_keeps_every_value(law, tmp_path):
    res = launch.run(law=law, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    before = gzip.decompress((DATA / f"paper_triangle_{law}.csv.gz").read_bytes()).decode()
    assert_keeps_every_column(before, (tmp_path / "run" / "trajectory.csv").read_text())


def assert_keeps_every_column(before: str, now: str) -> None:
    """Every column `before` has holds the same bytes in `now`, row by row; the columns added
    since (the estimate's) are empty: the truth profile makes no estimate."""
    old, new = before.splitlines(), now.splitlines()
    assert len(new) == len(old)
    width = len(old[0].split(","))
    assert new[0].split(",")[:width] == old[0].split(",")
    assert new[0].split(",")[width:] == ["xe_east_m", "ye_north_m", "ze_up_m"]
    for a, b in zip(old, new, strict=True):
        cells = b.split(",")
        assert ",".join(cells[:width]) == a
        if b is not new[0]:
            assert cells[width:] == ["", "", ""]


# --- the registry -----------------------------------------------------------------------


def test_the_registry_is_the_one_list():
    assert registry.names()[:3] == ("paper", "tracking", "integral")
    assert [registry.builtin_index(n) for n in ("paper", "tracking", "integral", "x:Y")] == [0, 1, 2, -1]
    helptext = subprocess.run(
        [sys.executable, "-m", "bridge.launch", "--help"], capture_output=True, text=True, timeout=60, cwd=ROOT
    ).stdout
    assert ", ".join(registry.names()) in " ".join(helptext.split())
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert "--law " + "|".join(registry.names()) + "|module:Class" in readme


def test_register_law_in_process_and_build_with_params():
    class Half(PositionLaw):
        defaults = {"k": 1.0}

        def update(self, inp):
            raise NotImplementedError

    registry.register_law("half_for_test", Half)
    try:
        law = registry.build("half_for_test", {"k": 3}, X8)
        assert law.params == {"k": 3.0} and isinstance(law.params["k"], float)
        assert "half_for_test" in registry.names()
    finally:
        registry.LAWS.unregister("half_for_test")
    with pytest.raises(ValueError, match="name"):
        registry.register_law("a:b", Half)


@pytest.mark.parametrize(
    "params,key",
    [
        ({"band_m": -1.0}, "band_m"),
        ({"overshoot": 2.0}, "overshoot"),
        ({"peak_time_s": "2"}, "peak_time_s"),
        ({"bandwidth": 1.0}, "bandwidth"),
    ],
)
def test_bad_parameters_are_named(params, key):
    with pytest.raises(registry.LawError, match=rf"^\[law\] {key} "):
        registry.build("integral", params, X8)


def test_check_params_rejects_other_types():
    assert check_params({"a": 1.0, "b": True, "c": None}, {"a": 2, "c": 0.5}) == {"a": 2.0, "b": True, "c": 0.5}
    for bad in ({"b": 1}, {"a": "x"}, {"a": float("nan")}, {"c": False}):
        with pytest.raises(LawParamError):
            check_params({"a": 1.0, "b": True, "c": None}, bad)


def test_scenario_law_table_is_validated_and_written_back(tmp_path):
    sc = scenario_mod.from_dict({"law": {"name": "integral", "ki_ratio": 0.3}})
    assert sc.law == "integral" and sc.law_params_dict == {"ki_ratio": 0.3}
    assert sc.to_dict()["law"] == {"name": "integral", "ki_ratio": 0.3}
    assert scenario_mod.with_overrides(sc, law="tracking").law_params == ()  # another law: not its keys
    with pytest.raises(scenario_mod.ScenarioError, match=r"law 'integral': \[law\] band_m must be > 0"):
        scenario_mod.from_dict({"law": {"name": "integral", "band_m": 0}})
    with pytest.raises(scenario_mod.ScenarioError, match="law must be a name"):
        scenario_mod.from_dict({"law": {"ki_ratio": 0.3}})


@pytest.mark.parametrize(
    "law,words",
    [
        ("nosuch_module_xyz:Law", "no module 'nosuch_module_xyz'"),
        ("json:NoSuchClass", "no class 'NoSuchClass' in the module 'json'"),
        ("os:sep", "is not a law"),
        ("json:JSONDecoder", "has no update(inp) method"),
        ("nosuchname", "no law 'nosuchname': the laws are paper, tracking, integral"),
    ],
)
def test_a_wrong_law_is_one_line_exit_2_and_nothing_starts(law, words, tmp_path):
    res = _launch(tmp_path, "--law", law)
    assert res.returncode == 2, res.stderr
    assert words in res.stderr and res.stderr.count("\n") == 1 and "Traceback" not in res.stderr
    assert not (tmp_path / "run").exists()


def test_bad_parameters_in_a_scenario_are_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[law]\nname = "integral"\nband_m = -0.1\n')
    res = _launch(tmp_path, "--scenario", str(bad))
    assert res.returncode == 2 and "band_m must be > 0" in res.stderr and res.stderr.count("\n") == 1
    assert not (tmp_path / "run").exists()


# --- a law from outside the repository ----------------------------------------------------


def _readme_law() -> tuple[str, str, str]:
    """The README's tutorial: (file name, its code, the command that flies it)."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Write your own law", 1)[1]
    name = re.search(r"`~/mylaws/(\w+\.py)`", section).group(1)
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    command = re.search(r"```sh\n(PYTHONPATH=.*?)\n```", section, re.S).group(1)
    return name, code, command


@pytest.mark.flight
def test_the_readme_law_flies_from_outside_the_repository(tmp_path):
    name, code, command = _readme_law()
    laws = tmp_path / "mylaws"
    laws.mkdir()
    (laws / name).write_text(code)
    spec = re.search(r"--law (\S+)", command).group(1)
    assert spec.split(":")[0] == Path(name).stem
    env = _env(laws)
    res = _launch(tmp_path, "--law", spec, "--check", env=env, timeout=180)
    assert res.returncode == 0, res.stdout + res.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["law"] == spec and m["steady_error_m"] < 0.02 and m["max_tilt_deg"] <= 30.0
    # the README's own figures ("It settles in 2.6 s to 0.009 m"), to the digits it quotes
    settle, steady = re.search(r"It settles in ([\d.]+) s to ([\d.]+) m", (ROOT / "README.md").read_text()).groups()
    assert m["settle_time_s"] == pytest.approx(float(settle), abs=0.05)
    assert m["steady_error_m"] == pytest.approx(float(steady), abs=0.0005)
    ref = subprocess.run(
        [sys.executable, "-m", "analysis.reference", "--law", spec, "--out", str(tmp_path / "ref")],
        capture_output=True,
        text=True,
        timeout=180,
        env=env,
        cwd=tmp_path,
    )
    assert ref.returncode == 0, ref.stderr
    rm = json.loads((tmp_path / "ref" / "metrics.json").read_text())
    assert rm["law"] == spec and rm["steady_error_m"] < 0.02 and rm["settle_time_s"] < 5.0


@pytest.mark.flight
def test_an_installed_package_declares_a_law_by_entry_point(tmp_path):
    pkg = tmp_path / "site"
    (pkg / "mylab_laws").mkdir(parents=True)
    (pkg / "mylab_laws" / "__init__.py").write_text(
        textwrap.dedent("""
        from controllers.position import TrackingLaw

        class Consensus(TrackingLaw):
            pass
    """)
    )
    dist = pkg / "mylab_laws-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mylab-laws\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[formation_sil.laws]\nconsensus = mylab_laws:Consensus\n")
    env = _env(pkg)
    helptext = subprocess.run(
        [sys.executable, "-m", "bridge.launch", "--help"], capture_output=True, text=True, timeout=60, env=env, cwd=ROOT
    ).stdout
    assert "consensus" in helptext
    res = _launch(tmp_path, "--law", "consensus", "--duration", "3", env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["law"] == "consensus"


# --- a law that fails in flight ------------------------------------------------------------

FAILING = """
import math
from controllers.law import PositionLaw, ThrustCommand
from controllers.position import TrackingLaw

class Raises(TrackingLaw):
    def update(self, inp):
        if inp.vehicle == 2 and inp.t >= 1.0:
            raise ZeroDivisionError("boom")
        return super().update(inp)

class NotFinite(TrackingLaw):
    def update(self, inp):
        if inp.vehicle == 3 and inp.t >= 1.0:
            return ThrustCommand(math.nan, (0.0, 0.0, 1.0))
        return super().update(inp)
"""


@pytest.mark.flight
@pytest.mark.parametrize(
    "cls,vehicle,what", [("Raises", 2, "raised ZeroDivisionError: boom"), ("NotFinite", 3, "which is not finite")]
)
def test_a_failing_law_stops_the_flight_cleanly_naming_law_and_vehicle(cls, vehicle, what, tmp_path, monkeypatch):
    (tmp_path / "failing_laws.py").write_text(FAILING)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    spec = f"failing_laws:{cls}"
    res = launch.run(law=spec, duration_s=5.0, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 1
    assert f"controller {vehicle}" in res.error and f"law {spec!r} on vehicle {vehicle} " in res.error
    assert what in res.error and res.error.endswith("at t = 1.000 s")
    assert not children_of(os.getpid())
    rows = trajectory.read_rows(tmp_path / "run" / f"vehicle{vehicle}.rows", len(aircraft_model.load().rotors))
    assert len(rows) == 90  # frames 0 .. 89, each flown before the law failed at frame 90
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["complete"] is False and m["error"] == res.error
    report = json.loads((tmp_path / "run" / f"vehicle{vehicle}.json").read_text())
    assert what in report["error"] and report["frames"] == 90


HANGING = '''
import time
from controllers.position import TrackingLaw

class Hang(TrackingLaw):
    """Vehicle 2's law stops answering for 30 s at t = 2 s."""

    def update(self, inp):
        if inp.vehicle == 2 and inp.t >= 2.0 and not getattr(self, "hung", False):
            self.hung = True
            time.sleep(30.0)
        return super().update(inp)
'''


@pytest.mark.flight
@pytest.mark.parametrize("pack", [0, 3], ids=["process pairs", "one pack"])
def test_a_law_that_hangs_is_named_and_not_the_vehicles_that_waited_for_it(pack, tmp_path, monkeypatch):
    """In lockstep the leader waits for vehicle 2 and vehicle 3 for the leader; the one to
    blame is vehicle 2's law (in a pack nobody waits, and the launcher ends it the same way)."""
    (tmp_path / "hang.py").write_text(HANGING)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    res = launch.run(law="hang:Hang", out=tmp_path / "run", plots=False, rrd=False, pack=pack)
    assert res.returncode == 1
    assert res.error.startswith("vehicle 2's law 'hang:Hang' has not returned for ")
    assert "at t = 2.000 s" in res.error
    assert "vehicle 3" not in res.error and "controller" not in res.error and "leader" not in res.error
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["error"] == res.error
    assert "raised" not in (json.loads((tmp_path / "run" / "vehicle2.json").read_text())["error"] or "")
    assert not children_of(os.getpid())


def test_the_reference_model_names_a_failing_law(tmp_path, monkeypatch, capsys):
    (tmp_path / "failing_laws.py").write_text(FAILING)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert reference.main(["--law", "failing_laws:Raises", "--duration", "2", "--out", str(tmp_path / "ref")]) == 1
    err = capsys.readouterr().err
    assert "law 'failing_laws:Raises' on vehicle 2 raised ZeroDivisionError: boom at t = 1.000 s" in err


# --- what a law is given --------------------------------------------------------------------


def test_a_law_hears_the_leader_and_gets_its_reference(monkeypatch):
    seen = []

    class Spy(registry.resolve("tracking")):
        def update(self, inp):
            seen.append(inp)
            return super().update(inp)

    registry.register_law("spy_for_test", Spy)
    try:
        sc = scenario_mod.from_dict({"law": "spy_for_test", "duration_s": 0.5})
        reference.fly(sc)
    finally:
        registry.LAWS.unregister("spy_for_test")
    assert all(isinstance(i, LawInput) and i.dt == pytest.approx(1 / 90) for i in seen)
    leader = [i for i in seen if i.vehicle == 1]
    follower = [i for i in seen if i.vehicle == 2]
    assert leader[0].heard == () and leader[45].ref.r == pytest.approx((0.25, 0.0, 2.0))
    assert leader[45].ref.v == (0.5, 0.0, 0.0) and leader[45].ref.a == (0.0, 0.0, 0.0)
    last = follower[-1]
    (h,) = last.heard
    assert h.vehicle == 1 and h.t_s == last.t
    assert last.ref.r == pytest.approx((h.r[0] - 2.6, h.r[1] - 1.5, h.r[2]))  # Eq. 30: the leader plus its slot
    assert isinstance(last.state, VehicleState) and isinstance(last.ref, Reference)


def _eq24to28_by_the_helpers(law, s, ref):
    """The paper's laws composed from law.altitude_thrust and law.horizontal_direction."""
    from controllers.law import altitude_thrust, horizontal_direction

    k = law.gains
    e = [s.r[i] - ref.r[i] for i in range(3)]
    ed = [s.v[i] - ref.v[i] for i in range(3)] if law.feed_forward else list(s.v)
    acc3 = -k.k1 * e[2] - k.k2 * ed[2] + (ref.a[2] if law.feed_forward else 0.0)
    acc12 = [-k.k3 * e[i] - k.k4 * ed[i] + (ref.a[i] if law.feed_forward else 0.0) for i in (0, 1)]
    f, _ = altitude_thrust(law.mass, law.g, s.R[2][2], acc3, law.limits)
    v, _ = horizontal_direction(law.mass, f, acc12, law.limits)
    return f, v


@pytest.mark.parametrize("name", ["paper", "tracking"])
def test_the_built_in_laws_written_out_give_the_helpers_bits_and_follow_new_gains(name):
    import dataclasses
    import math

    from controllers.cascade import VehicleController
    from controllers.law import StateLaw

    law = registry.build(name, {}, X8)
    assert StateLaw.direct(law) == law.thrust  # the controller calls thrust() without a LawInput
    rng = np.random.default_rng(7)
    c, sn = math.cos(0.3), math.sin(0.3)
    tilted = ((c, 0.0, sn), (0.0, 1.0, 0.0), (-sn, 0.0, c))
    for k in range(300):
        s = VehicleState(0.0, tuple(rng.normal(0, 3, 3)), tuple(rng.normal(0, 2, 3)), tilted, (0.0, 0.0, 0.0))
        ref = Reference(tuple(rng.normal(0, 3, 3)), tuple(rng.normal(0, 1, 3)), tuple(rng.normal(0, 1, 3)))
        if k % 3 == 0:  # the line's reference: no acceleration at all
            ref = Reference(ref.r, ref.v)
        assert law.thrust(s, ref, 1 / 90) == _eq24to28_by_the_helpers(law, s, ref)
        assert law.update(LawInput(0.0, 1 / 90, s, ref, (), 1)) == law.thrust(s, ref, 1 / 90)
    # a ground station's PARAM_SET replaces the gains and the limits: thrust() reads the new ones
    s = VehicleState(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), tilted, (0.0, 0.0, 0.0))
    ref = Reference((3.0, 0.0, 2.0))
    before = law.thrust(s, ref, 1 / 90)
    law.gains = dataclasses.replace(law.gains, k1=2 * law.gains.k1, k3=2 * law.gains.k3)
    law.limits = dataclasses.replace(law.limits, phi_max_rad=math.radians(10.0))
    after = law.thrust(s, ref, 1 / 90)
    assert after != before and after == _eq24to28_by_the_helpers(law, s, ref)
    assert math.degrees(math.acos(after[1][2])) == pytest.approx(10.0)
    ctrl = VehicleController(aircraft_model.load(), law)
    assert ctrl.step(s, ref).f == after[0]


def test_acceleration_laws_are_saturated_by_the_airframe_limits():
    from controllers.cascade import VehicleController
    from controllers.law import Acceleration

    class Wild(PositionLaw):
        def update(self, inp):
            return Acceleration((50.0, 0.0, 100.0))

    c = VehicleController(aircraft_model.load(), Wild({}, X8))
    level = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    out = c.step(
        VehicleState(0.0, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), level, (0.0, 0.0, 0.0)), Reference((0.0, 0.0, 2.0))
    )
    assert out.f == X8.limits.f_max_n
    assert np.degrees(np.arccos(out.v_des[2])) == pytest.approx(30.0)


def test_the_stall_watch_reports_a_period_that_runs_long_and_its_end():
    from types import SimpleNamespace

    from nodes.stall import StallWatch

    law = registry.build("tracking", {}, Airframe.from_model(aircraft_model.load()))
    node = SimpleNamespace(
        i=2, busy_since=10.0, busy_t=2.0, step=SimpleNamespace(law_name="tracking", cascade=SimpleNamespace(law=law))
    )
    lines = []
    watch = StallWatch([node], emit=lines.append, report_after_s=2.0)
    watch.check(now=11.0)
    assert lines == []  # 1 s is not a stall
    watch.check(now=12.5)
    watch.check(now=13.0)  # reported once
    assert [json.loads(x[6:]) for x in lines] == [{"vehicle": 2, "what": "per-vehicle step", "t_s": 2.0, "for_s": 2.5}]
    node.busy_since = None
    watch.check(now=14.0)
    assert lines[-1] == 'UNSTALL {"vehicle": 2}'
