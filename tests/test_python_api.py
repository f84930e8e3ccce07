"""The Python front door (formation_sil): docs/python.md's walk-through runs as written."""

import re
from pathlib import Path

import pytest

import formation_sil as fs

ROOT = Path(__file__).resolve().parent.parent
GUIDE = ROOT / "docs" / "python.md"


@pytest.mark.flight
def test_the_python_guides_walk_through_runs(tmp_path, monkeypatch, capsys):
    blocks = re.findall(r"```python\n(.*?)```", GUIDE.read_text(), re.S)
    assert len(blocks) >= 6
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    for n, code in enumerate(blocks):
        exec(compile(code, f"docs/python.md block {n + 1}", "exec"), ns)
    printed = capsys.readouterr().out
    run, windy_run, again = ns["run"], ns["windy_run"], ns["again"]
    assert run.folder == Path("runs/walkthrough") and (tmp_path / "runs/walkthrough/metrics.json").is_file()
    assert run.passed and run.error is None and run.metrics["duration_s"] == 8.0
    assert run.metrics["steady_error_m"] < 0.02 and run.metrics["vehicles"] == 3
    assert windy_run.metrics["vehicles"] == 4 and windy_run.metrics["wind"]["speed_m_s"] == 2.0
    assert not windy_run.passed and windy_run.metrics["steady_error_m"] > 0.02  # as the guide says
    assert again.metrics == run.metrics and again.scenario == ns["short"]
    assert any(p.suffix == ".png" for p in ns["figures"])
    assert ns["sc"].duration_s == 20.0 and ns["short"].duration_s == 8.0  # replace made a new one
    assert "'wind.speed'" in ns["refused"] and "speed_m_s" in ns["refused"]
    assert ns["line"].formation.shape == "line" and ns["line"].vehicles == 5
    assert len(ns["v2"]["t_s"]) == 721 and (ns["v2"]["vehicle"] == 2).all()
    assert "paper_triangle" in printed


def test_fly_takes_every_flight_option_and_no_other():
    from sil import options

    assert set(fs.OPTIONS) == set(options.NAMES) - {"realtime"} and set(options.FIELD_DOCS) == set(options.NAMES)


def test_the_front_door_flies_as_the_command_line_does_but_quiet_and_without_figures():
    from dataclasses import replace

    from sil import launch

    cli = launch.options_from(launch.parser().parse_args([]))
    assert fs.DEFAULTS == replace(cli, plots=False, quiet=True)
    assert fs.OPTIONS["warm_start"].endswith("(default True)") and fs.OPTIONS["plots"].endswith("(default False)")


def test_fly_refuses_an_option_it_does_not_have():
    with pytest.raises(TypeError, match="no option 'realtim'.*the options are gcs"):
        fs.fly("paper_triangle", realtim=True)
    with pytest.raises(TypeError, match="no option 'vehicles'.*Scenario.replace"):
        fs.fly("paper_triangle", vehicles=4)


def test_a_scenario_is_validated_as_the_command_line_validates_it():
    with pytest.raises(fs.ScenarioError, match="vehicles must be a whole number >= 1"):
        fs.Scenario.from_dict({"vehicles": 0})
    with pytest.raises(fs.ScenarioError, match="unknown key 'shap'"):
        fs.Scenario.from_dict({"formation": {"shap": "line"}})
    with pytest.raises(fs.ScenarioError, match="does not exist, nor is it a shipped scenario"):
        fs.Scenario.load("no_such_scenario")
    sc = fs.Scenario.load("diamond_circle")
    assert sc.replace({}) == sc and hash(sc.replace({})) == hash(sc)
    assert sc.replace({"law": "integral"}).law == "integral"
    with pytest.raises(fs.ScenarioError, match=r"\[topology\] kind must be star, chain, mesh or follows, got 'ring'"):
        sc.replace({"topology.kind": "ring"})


def test_a_run_folder_that_is_not_one_is_named():
    with pytest.raises(FileNotFoundError, match="is not a run folder: it has no metrics.json"):
        fs.Run.open(ROOT / "docs")
