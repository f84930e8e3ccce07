"""The guides' references held to the code: every generated table is current, and every list
it is made from is the code's own (the keys the validator accepts and the defaults it
resolves, the launcher's options, trajectory.csv's columns, metrics.json's keys, the sweep
file's fields, the ground-station parameters, and the MAVLink a vehicle takes)."""

import inspect
import json
import re
from pathlib import Path

import pytest

from analysis import docref, sweep_spec
from bridge import trajectory
from bridge.mavlink_io import mavlink2 as M
from controllers import paths
from controllers import scenario_keys as sk
from controllers.params import PARAM_DOCS
from controllers.step import VehicleStep
from nodes import gcs, gcs_protocol
from sil import launch, runfolder
from sil import scenario as scenario_mod
from tests.test_gcs_steering import _ack, _flying, _long, _texts

ROOT = Path(__file__).resolve().parents[1]


def test_every_generated_block_in_the_guides_is_current():
    assert docref.update(check=True) == [], "run python -m analysis.docref"


# --- scenario keys -----------------------------------------------------------------------

PATH_REQUIRED = {
    "line": {},
    "waypoints": {"waypoints_m": [[0, 0, 2], [10, 0, 2]]},
    "circle": {"center_m": [0, 10, 2], "radius_m": 10.0},
    "figure8": {"center_m": [0, 0, 2], "size_m": 20.0, "period_s": 80.0},
}
UNKNOWN = "zz_not_a_key"


def _probe(table: str) -> dict:
    """A scenario with an unknown key in `table`: the validator's refusal lists what it accepts."""
    bad = {UNKNOWN: 1}
    if table == "":
        return bad
    if table.startswith("leader."):
        return {"leader": {"path": table.split(".")[1], **PATH_REQUIRED[table.split(".")[1]], **bad}}
    if table == "events":
        return {"events": [{"at_s": 1.0, **bad}]}
    if table.startswith("events."):
        return {"events": [{"at_s": 1.0, table.split(".")[1]: bad}]}
    if table.startswith("links."):
        return {"links": {table.split(".")[1]: bad}}
    if table.startswith("sensors."):
        return {"sensors": {"profile": "gnss", table.split(".")[1]: bad}}
    if table == "estimator":
        return {"sensors": {"profile": "gnss"}, "estimator": {"name": "ekf", **bad}}
    return {table: bad}


def _accepted(table: str) -> set[str]:
    with pytest.raises(scenario_mod.ScenarioError) as e:
        scenario_mod.from_dict(_probe(table))
    m = re.search(r"unknown key '" + UNKNOWN + r"'.*\(accepted: ([^)]*)\)", str(e.value))
    assert m, f"{table or 'the top level'}: {e.value}"
    return set(m.group(1).split(", "))


@pytest.mark.parametrize(
    "table", [t for t in sk.tables() if t not in ("law", "leader", "estimator")], ids=lambda t: t or "top"
)
def test_the_reference_lists_exactly_the_keys_the_validator_accepts(table):
    documented = set(sk.keys_of(table))
    if table.startswith("leader."):
        documented |= set(sk.keys_of("leader"))  # path, yaw, yaw_deg: every path's
    accepted = _accepted(table)
    assert accepted - documented == set(), f"accepted but not in docs/scenarios.md: {sorted(accepted - documented)}"
    assert documented - accepted == set(), f"documented but refused: {sorted(documented - accepted)}"


def test_an_estimator_table_is_its_name_and_the_estimators_own_keys():
    assert sk.keys_of("estimator") == ["name"]
    sc = scenario_mod.from_dict({"sensors": {"profile": "rtk"}, "estimator": {"name": "ekf", "gate_sigma": 4.0}})
    assert sc.estimator == "ekf" and sc.estimator_params_dict == {"gate_sigma": 4.0}


def test_a_law_table_is_its_name_and_the_laws_own_keys():
    assert sk.keys_of("law") == ["name"]
    sc = scenario_mod.from_dict({"law": {"name": "integral", "band_m": 0.2}})
    assert sc.law == "integral" and sc.law_params_dict == {"band_m": 0.2}


def _resolved_default(table: str, key: str):
    d = scenario_mod.from_dict({}).to_dict()
    if table == "" and key in ("sensors", "estimator"):  # left out of a resolved scenario without sensors
        return _resolved_default(key, "profile" if key == "sensors" else "name")
    if table == "":
        return d["law"]["name"] if key == "law" else d[key]
    if table == "leader.line" or (table == "leader" and key == "path"):
        return d["leader"][key]
    if table.startswith("leader"):
        kind = table.split(".")[1] if "." in table else "line"
        cls = {"line": paths.Line, "waypoints": paths.Waypoints, "circle": paths.Circle, "figure8": paths.Figure8}[kind]
        p = inspect.signature(cls.__init__).parameters[key]
        return sk.REQUIRED if p.default is inspect.Parameter.empty else (sk.NOT_SET if p.default is None else p.default)
    if table == "events":
        return inspect.signature(scenario_mod.Event).parameters[key].default
    if table == "topology" and key == "follows":
        return sk.NOT_SET if "follows" not in d["topology"] else d["topology"]["follows"]
    if table == "links":
        return d["links"].get(key, sk.NOT_SET)
    if table.startswith("links."):
        return d["links"][table.split(".")[1]][key]
    if table == "guidance":
        return getattr(scenario_mod.Scenario().guidance, key)
    if table == "formation":
        return d["formation"].get(key, sk.NOT_SET)
    if table == "sensors":
        return scenario_mod.from_dict({}).sensors.profile
    if table == "estimator":
        return scenario_mod.from_dict({}).estimator
    return d[table].get(key, sk.NOT_SET)


@pytest.mark.parametrize(
    "row",
    [
        k
        for k in sk.KEYS
        if k.type not in ("table", "array of tables")
        and k.table not in ("law", "events.formation", "events.motor_failure", "events.imu_bias_step")
        and not k.table.startswith("sensors.")  # each profile has its own: docs/sensors.md's table
        and not (k.table == "events" and k.default is sk.NOT_SET)
        and not (k.table == "formation" and k.key in ("speed_m_s", "altitude_m"))
    ],
    ids=lambda k: f"{k.table or 'top'}.{k.key}",
)
def test_every_documented_default_is_the_one_the_validator_resolves(row):
    got = _resolved_default(row.table, row.key)
    if row.default is sk.REQUIRED:
        assert got is sk.REQUIRED or got is inspect.Parameter.empty
    elif row.default is sk.NOT_SET:
        assert got is sk.NOT_SET or got is None or got == ()
    else:
        assert got == row.default


def test_every_documented_key_flies_the_windy_lossy_scenario():
    """The shipped scenario that spells out [wind] and [links] validates."""
    sc = scenario_mod.load(scenario_mod.SCENARIO_DIR / "windy_lossy.toml")
    assert sc.wind.speed_m_s > 0 and sc.leader_link.loss > 0 and sc.sim_link.loss > 0 and sc.leader_link.outages_s


# --- the launcher's options --------------------------------------------------------------


def test_the_readmes_option_list_is_the_launchers():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Options", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"(--[a-z][a-z-]*)", section))
    options = {max(a.option_strings, key=len) for a in launch.parser()._actions if a.option_strings} - {"--help"}
    assert listed - options == set(), f"the README names options the launcher does not have: {listed - options}"
    assert options - listed == set(), f"the README's option list misses: {options - listed}"


# --- outputs -----------------------------------------------------------------------------


@pytest.mark.parametrize("rotors", [4, 8])
def test_the_trajectory_columns_documented_are_the_writers(rotors):
    documented = []
    for name in trajectory.COLUMN_DOCS:
        documented += [f"T{j}" for j in range(1, rotors + 1)] if name == "T{n}" else [name]
    assert tuple(documented) == trajectory.columns(rotors)


@pytest.mark.flight
def test_the_metrics_keys_documented_are_what_a_flight_writes(tmp_path):
    res = launch.run(duration_s=1.0, out=tmp_path / "run", plots=False, rrd=False, tlog=False)
    assert res.returncode == 0, res.error
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    documented = set(runfolder.METRIC_DOCS) - set(runfolder.REALTIME_ONLY) - set(runfolder.SENSING_ONLY)
    assert set(m) - documented == set(), f"written but not in docs/reference.md: {sorted(set(m) - documented)}"
    assert documented - set(m) == set(), f"documented but not written: {sorted(documented - set(m))}"
    per_vehicle = runfolder.METRIC_DOCS["per_vehicle"][1]
    assert all(f"`{k}`" in per_vehicle for k in m["per_vehicle"][0])


def test_the_sweep_fields_documented_are_the_sweep_files():
    assert {k for k in sweep_spec.FIELD_DOCS if "." not in k} == sweep_spec.KEYS
    with pytest.raises(sweep_spec.SweepError, match="needs samples"):  # random.samples is required with [random]
        sweep_spec.from_dict({"scenario": "paper_triangle", "random": {"wind.from_deg": {"uniform": [0.0, 1.0]}}})


# --- the ground station ----------------------------------------------------------------


@pytest.mark.parametrize("law", ["tracking", "paper", "integral", "examples.repulsion_law:RepulsiveTracking"])
def test_every_parameter_a_vehicle_has_is_documented(law):
    names = VehicleStep(1, scenario_mod.from_dict({"law": law})).params.names
    assert set(names) <= set(PARAM_DOCS), set(names) - set(PARAM_DOCS)
    if law == "integral":  # the law with every gain has every parameter
        assert set(names) == set(PARAM_DOCS)


def _all_commands() -> list[int]:
    return sorted(v for v in M.enums["MAV_CMD"] if M.enums["MAV_CMD"][v].name != "MAV_CMD_ENUM_END")


def test_every_command_documented_is_handled_and_every_other_is_unsupported():
    link = _flying(1)
    for command in _all_commands():
        result = _ack(_long(link, command)).result
        name = M.enums["MAV_CMD"][command].name
        if command in gcs_protocol.COMMANDS:
            assert result != M.MAV_RESULT_UNSUPPORTED, name
        else:
            assert result == M.MAV_RESULT_UNSUPPORTED, name


def test_messages_outside_the_list_are_ignored_and_the_stream_is_documented():
    link = _flying(1)
    g = M.MAVLink(None, srcSystem=255, srcComponent=190)
    from tests.test_gcs_steering import _send

    for msg in (
        g.heartbeat_encode(6, 8, 0, 0, 4),
        g.param_ext_request_list_encode(1, 1),
        g.mission_write_partial_list_encode(1, 1, 0, 1, 0),
    ):
        assert msg.get_type() not in gcs_protocol.MESSAGES_IN and _send(link, msg, g) == []
    streamed = [M.mavlink_map[mid].msgname for mid in gcs.STREAM_ORDER]
    assert streamed == list(gcs_protocol.STREAMED)


def test_pause_and_continue_mean_what_mavlink_says():
    link = _flying(1)
    step = link.step
    from controllers import guidance

    step.command(0.0, guidance.SetMission((guidance.MissionItem((0.0, 5.0, 2.0)),)))
    assert _ack(_long(link, M.MAV_CMD_DO_PAUSE_CONTINUE, 1)).result == M.MAV_RESULT_ACCEPTED
    assert step.guidance.mode == "mission"
    assert _ack(_long(link, M.MAV_CMD_DO_PAUSE_CONTINUE, 0)).result == M.MAV_RESULT_ACCEPTED
    assert step.guidance.mode == "hold"
    replies = _long(link, M.MAV_CMD_DO_PAUSE_CONTINUE, 2)
    assert _ack(replies).result == M.MAV_RESULT_DENIED and "param1 is 0 (pause) or 1 (continue)" in _texts(replies)
    assert step.guidance.mode == "hold"
