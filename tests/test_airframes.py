"""Airframes: the Iris beside the X8, chosen for the fleet or per vehicle, rotor counts from the model."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aircraft import model as aircraft_model
from analysis import reference, sysid
from bridge import trajectory, xplane
from nodes.fdm import Multirotor
from nodes.simnode import SimNode
from sil import launch
from sil import scenario as scenario_mod
from tests.conftest import children_of

IRIS = aircraft_model.load("iris")


def test_the_iris_is_pxs_published_model():
    assert aircraft_model.airframes() == ("gyro200_x8", "iris")
    assert IRIS.mass_kg == 1.5
    assert IRIS.inertia_kgm2 == pytest.approx((0.029125, 0.029125, 0.055225), rel=1e-9)
    assert len(IRIS.rotors) == 4
    assert IRIS.kf_n == pytest.approx(5.84e-06 * 1100.0**2, rel=1e-5)
    assert IRIS.ktau_nm == pytest.approx(0.06 * IRIS.kf_n, rel=1e-5)
    assert [r.position_m[:2] for r in IRIS.rotors] == [(0.13, -0.22), (-0.13, 0.2), (0.13, 0.22), (-0.13, -0.2)]
    assert [r.spin for r in IRIS.rotors] == [-1, -1, 1, 1]  # PX4: ccw, ccw, cw, cw
    assert IRIS.motor_tau_s == pytest.approx((0.0125 + 0.025) / 2, rel=1e-5)
    header = IRIS.xml_path.read_text().split("-->", 1)[0]
    for source in ("iris.sdf", "motorConstant 5.84e-06", "momentConstant 0.06", "maxRotVelocity 1100"):
        assert source in header


def test_the_iris_hovers_open_loop_at_its_hover_throttle():
    o = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9, vehicle="iris")
    assert o.state().throttles == pytest.approx((IRIS.hover_throttle,) * 4, abs=1e-12)
    o.step(360)
    s = o.state()
    assert abs(s.r[2] - 2.0) < 0.01 and math.hypot(*s.v) < 0.01


def test_an_iris_sim_node_takes_four_throttles_and_ignores_the_other_slots():
    fdm = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9, vehicle="iris")

    class Sock:
        def sendto(self, data, addr):
            return len(data)

    node = SimNode(fdm, Sock(), control_rate_hz=90.0, lockstep=True)
    node.owner = ("127.0.0.1", 5)
    frame = xplane.encode_data({1: (xplane.NO_VALUE, 0.0), 25: (0.5, 0.6, 0.7, 0.8, 1.0, 1.0, 1.0, 1.0)})
    node.handle(frame, ("127.0.0.1", 5))
    assert node.throttles == pytest.approx([0.5, 0.6, 0.7, 0.8]) and node.k == 1  # float32 on the wire
    assert xplane.decode_state(node._state_packet).throttles[4:] == (0.0,) * 4


@pytest.mark.parametrize(
    "value,words",
    [
        ("nope", "no airframe 'nope' (the airframes are gyro200_x8, iris)"),
        (["iris"], "vehicle lists 1 airframes for 3 vehicles"),
        (3, "vehicle must be an airframe name"),
    ],
)
def test_a_wrong_airframe_is_named(value, words):
    with pytest.raises(scenario_mod.ScenarioError) as e:
        scenario_mod.from_dict({"vehicle": value})
    assert words in str(e.value)


def test_a_wrong_airframe_on_the_command_line_is_exit_2(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "bridge.launch", "--vehicle", "nope", "--out", str(tmp_path / "run")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2 and "no airframe 'nope' (the airframes are gyro200_x8, iris)" in res.stderr
    assert res.stderr.count("\n") == 1 and not (tmp_path / "run").exists()
    res = subprocess.run(
        [sys.executable, "-m", "analysis.sysid", "--vehicle", "nope"], capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 2 and "gyro200_x8, iris" in res.stderr


def _paper_checks(m, row: tuple[str, str] | None = None):
    """The paper's checks, and the figures docs/airframes.md quotes for (fleet, model)."""
    assert m["steady_error_m"] < 0.02, m["steady_error_m"]
    assert m["settle_time_s"] is not None and m["settle_time_s"] < 5.0
    assert m["max_tilt_deg"] <= 30.0
    if row is not None:
        from tests.conftest import _near, assert_near_documented

        guide = (Path(__file__).resolve().parents[1] / "docs" / "airframes.md").read_text()
        cells = re.search(
            rf"^\| {re.escape(row[0])} \| {row[1]} \| ([\d.]+) s \| (<?\s*[\d.]+) m \| ([\d.]+) deg \|$", guide, re.M
        ).groups()
        steady = ("<", float(cells[1][1:])) if cells[1].startswith("<") else _near(cells[1])
        assert_near_documented(_near(cells[0]), m["settle_time_s"], f"{row} settle time")
        assert_near_documented(steady, m["steady_error_m"], f"{row} steady error")
        assert_near_documented(_near(cells[2]), m["max_tilt_deg"], f"{row} max tilt")


@pytest.mark.flight
def test_the_iris_flies_the_paper_triangle_alone(tmp_path):
    res = launch.run(vehicle="iris", out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    _paper_checks(res.metrics, ("3 Iris", "SIL"))
    assert res.metrics["airframes"] == ["iris"] * 3
    traj = trajectory.read(tmp_path / "run" / "trajectory.csv")
    assert [c for c in traj if c.startswith("T") and c[1:].isdigit()] == ["T1", "T2", "T3", "T4"]
    assert np.all(np.abs(traj["f_cmd_n"] - IRIS.mass_kg * IRIS.world.g0_m_s2) < 3.0)
    _paper_checks(reference.run(tmp_path / "ref", vehicle="iris"), ("3 Iris", "analytical"))
    assert not children_of(__import__("os").getpid())


@pytest.mark.flight
def test_a_mixed_fleet_of_x8_and_iris(tmp_path):
    mixed = tmp_path / "mixed.toml"
    mixed.write_text('name = "mixed"\nvehicle = ["gyro200_x8", "iris", "iris"]\n')
    res = launch.run(scenario=mixed, out=tmp_path / "run", plots=False, rrd=False)
    assert res.returncode == 0, res.error
    _paper_checks(res.metrics, ("X8 leading 2 Iris", "SIL"))
    traj = trajectory.read(tmp_path / "run" / "trajectory.csv")
    x8, iris = traj["vehicle"] == 1, traj["vehicle"] == 2
    assert np.all(np.isfinite(traj["T8"][x8])) and np.all(np.isnan(traj["T5"][iris]))  # a quad has no 5th rotor
    hb = json.loads((tmp_path / "run" / "vehicle2.json").read_text())
    assert hb["airframe"] == "iris"
    _paper_checks(reference.run(tmp_path / "ref", scenario=mixed), ("X8 leading 2 Iris", "analytical"))


@pytest.mark.flight
def test_sysid_identifies_the_iris_within_2_percent(tmp_path):
    assert sysid.main(["--vehicle", "iris", "--json", str(tmp_path / "iris.json")]) == 0
    out = json.loads((tmp_path / "iris.json").read_text())
    assert out["airframe"] == "iris"
    assert out["kf"]["declared"] == pytest.approx(IRIS.kf_n) and out["I3"]["declared"] == pytest.approx(0.055225)
    for key in ("kf", "ktau", "I1", "I2", "I3"):
        assert abs(out[key]["rel_error"]) < 0.02, (key, out[key])
    assert out["motor_tau_s"]["estimate"] == pytest.approx(IRIS.motor_tau_s, rel=0.10)
    # docs/airframes.md's table of this identification, to the digits it quotes
    guide = (Path(__file__).resolve().parents[1] / "docs" / "airframes.md").read_text()
    for key in ("kf", "ktau", "I1", "I2", "I3"):
        identified = re.search(rf"^\| {key} \([^)]*\) \| [\d.]+ \| ([\d.]+) \|", guide, re.M).group(1)
        assert abs(out[key]["estimate"] - float(identified)) <= 0.00005 + 1e-12, (key, out[key])
    lag = re.search(r"Motor lag found: ([\d.]+) ms", guide).group(1)
    assert abs(1e3 * out["motor_tau_s"]["estimate"] - float(lag)) <= 0.05 + 1e-9


# --- an airframe from a folder of one's own ------------------------------------------------------

HEXA_ARM_M = 0.30


def write_hexacopter(root: Path, name: str = "hexa") -> Path:
    """A six-rotor airframe in root/name/, made from the Iris's XML: 2.0 kg, I = 0.040 /
    0.040 / 0.075 kg m^2, rotors 0.30 m out at 30 + 60 k deg with alternating spins,
    kf 6.0 N, ktau 0.36 N m, the Iris's 18.75 ms motor lag."""
    folder = root / name
    folder.mkdir(parents=True)
    xml = IRIS.xml_path.read_text()
    xml = xml.replace('<fdm_config name="iris"', f'<fdm_config name="{name}"')
    for axis, value in (("ixx", 0.040), ("iyy", 0.040), ("izz", 0.075)):
        xml = re.sub(rf'<{axis} unit="SLUG\*FT2"> [\d.]+ </{axis}>', f'<{axis} unit="KG*M2"> {value} </{axis}>', xml)
    xml = re.sub(r'<emptywt unit="KG"> [\d.]+ </emptywt>', '<emptywt unit="KG"> 2.0 </emptywt>', xml)
    fcs = "".join(f"    <property> fcs/rotor{n}/cmd-norm </property>\n" for n in range(1, 7))
    lags = "".join(
        f"""      <lag_filter name="fcs/rotor{n}/pos-norm">
        <input>fcs/rotor{n}/cmd-norm</input>
        <c1> 53.3333 </c1>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </lag_filter>
"""
        for n in range(1, 7)
    )
    xml = re.sub(
        r'<flight_control name="rotors">.*</flight_control>',
        f'<flight_control name="rotors">\n{fcs}    <channel name="motor lag">\n{lags}    </channel>\n'
        "  </flight_control>",
        xml,
        flags=re.S,
    )
    rotors = []
    for n in range(1, 7):
        ang = math.radians(30.0 + 60.0 * (n - 1))
        x, y = HEXA_ARM_M * math.cos(ang), HEXA_ARM_M * math.sin(ang)  # FLU
        spin_z = -1 if n % 2 else 1  # JSBSim body Z down: -1 is a reaction about +Z up
        rotors.append(f"""    <force name="rotor{n}" frame="BODY">
      <function> <product> <property>fcs/rotor{n}/pos-norm</property> <property>rotor/kf-N</property>
        <property>rotor/lbf-per-N</property> </product> </function>
      <location unit="M"> <x> {-x:.6f} </x> <y> {-y:.6f} </y> <z> 0.023 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor{n}-reaction" frame="BODY">
      <function> <product> <property>fcs/rotor{n}/pos-norm</property> <property>rotor/ktau-Nm</property>
        <property>rotor/lbfft-per-Nm</property> </product> </function>
      <direction> <x> 0 </x> <y> 0 </y> <z> {spin_z} </z> </direction>
    </moment>
""")
    xml = re.sub(
        r"<external_reactions>.*</external_reactions>",
        """<external_reactions>
    <property value="6.0"> rotor/kf-N </property>
    <property value="0.36"> rotor/ktau-Nm </property>
    <property value="0.12"> rotor/prop-radius-m </property>
    <property value="0.2248089431"> rotor/lbf-per-N </property>
    <property value="0.7375621493"> rotor/lbfft-per-Nm </property>
"""
        + "".join(rotors)
        + "  </external_reactions>",
        xml,
        flags=re.S,
    )
    (folder / f"{name}.xml").write_text(xml)
    spec = (IRIS.xml_path.parent / "control.toml").read_text()
    spec = re.sub(r"f_max_n = [\d.]+", "f_max_n = 30.6", spec)  # 85 % of six rotors' 36 N
    (folder / "control.toml").write_text(spec)
    return folder


def test_an_airframe_from_a_folder_of_ones_own_is_found_first(tmp_path, monkeypatch):
    write_hexacopter(tmp_path)
    assert "hexa" not in aircraft_model.airframes()
    monkeypatch.setenv(aircraft_model.PATH_VARIABLE, str(tmp_path))
    assert "hexa" in aircraft_model.airframes()
    hexa = aircraft_model.load("hexa")
    assert len(hexa.rotors) == 6 and hexa.mass_kg == 2.0 and hexa.xml_path.parent.parent == tmp_path
    assert hexa.inertia_kgm2 == (0.040, 0.040, 0.075) and hexa.arm_length_m == pytest.approx(HEXA_ARM_M, abs=1e-5)
    assert [r.spin for r in hexa.rotors] == [1, -1, 1, -1, 1, -1]
    # a folder of one's own stands in for a shipped airframe of the same name
    shadow = tmp_path / "shadow"
    write_hexacopter(shadow, "iris")
    monkeypatch.setenv(aircraft_model.PATH_VARIABLE, f"{shadow}:{tmp_path}")
    assert len(aircraft_model.load("iris").rotors) == 6
    monkeypatch.delenv(aircraft_model.PATH_VARIABLE)
    assert len(aircraft_model.load("iris").rotors) == 4
    with pytest.raises(aircraft_model.ModelError, match="no airframe 'hexa'.*looked in"):
        aircraft_model.load("hexa")


@pytest.mark.flight
def test_a_hexacopter_from_a_temporary_folder_flies_and_is_identified_within_2_percent(tmp_path, monkeypatch):
    write_hexacopter(tmp_path / "frames")
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--vehicle",
            "hexa",
            "--aircraft-path",
            str(tmp_path / "frames"),
            "--out",
            str(tmp_path / "run"),
            "--no-plots",
            "--no-rrd",
            "--check",
        ],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["airframes"] == ["hexa"] * 3 and m["steady_error_m"] < 0.02
    traj = trajectory.read(tmp_path / "run" / "trajectory.csv")
    assert "T6" in traj and "T7" not in traj  # six throttle columns
    monkeypatch.setenv(aircraft_model.PATH_VARIABLE, str(tmp_path / "frames"))
    hexa = aircraft_model.load("hexa")
    est = sysid.estimate(sysid.fly(seed=1, vehicle="hexa"), hexa)
    for key, value in sysid.declared(hexa).items():
        assert est[key] == pytest.approx(value, rel=0.02), (key, est[key], value)
    with pytest.raises(aircraft_model.ModelError, match="is not a folder"):
        aircraft_model.use_path(str(tmp_path / "nowhere"))
