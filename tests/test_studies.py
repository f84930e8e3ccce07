"""The paper's studies through the SIL: Fig. 6 comparison, Fig. 8 wind, integral law, animation."""

import json

import pytest

from analysis import animate, compare, wind_study
from sil import launch

pytestmark = pytest.mark.flight


def test_sil_stays_within_5_cm_of_the_analytical_model(tmp_path):
    r = compare.run(tmp_path)
    assert r["within_bound"]
    assert all(d < 0.05 for d in r["max_deviation_m"].values()), r["max_deviation_m"]
    # what is left once the model has the vehicle's drag too is the motor lag: smaller still
    assert all(d < 0.02 for d in r["attribution"]["sil_vs_reference_with_drag_m"].values())
    saved = json.loads((tmp_path / "comparison.json").read_text())
    assert set(saved["max_deviation_m"]) == {"1", "2", "3"}
    assert (tmp_path / "time_response.png").stat().st_size > 0
    # an existing run folder is compared as it is, not flown again
    again = compare.run(tmp_path / "again", sil_run=tmp_path / "sil")
    assert again["max_deviation_m"] == r["max_deviation_m"] and not (tmp_path / "again" / "sil").exists()


@pytest.fixture(scope="module")
def wind(tmp_path_factory):
    out = tmp_path_factory.mktemp("wind")
    return out, wind_study.run(out, speeds=(0.0, 4.0), laws=("tracking", "integral"))


def test_wind_study_writes_fig8_and_its_table(wind):
    out, r = wind
    assert (out / "fig8.png").stat().st_size > 0
    table = json.loads((out / "wind_study.json").read_text())
    for law in ("tracking", "integral"):
        for v in ("0", "4"):
            assert set(table["laws"][law][v]) >= {"steady_error_m", "settle_time_s"}
    # constant wind pushes a PD formation off its slots...
    assert r["laws"]["tracking"]["4"]["steady_error_m"] > 10 * r["laws"]["tracking"]["0"]["steady_error_m"]


def test_integral_law_holds_formation_in_4_m_s_wind_5_times_better(wind):
    _, r = wind
    tracking = r["laws"]["tracking"]["4"]["steady_error_m"]
    integral = r["laws"]["integral"]["4"]["steady_error_m"]
    assert integral * 5 <= tracking, (integral, tracking)
    assert r["laws"]["integral"]["4"]["settle_time_s"] is not None


def test_turbulence_is_seeded(tmp_path):
    a, b, c = (
        launch.run(
            duration_s=3.0, wind_speed=4.0, turbulence="light", seed=seed, out=tmp_path / x, plots=False, rrd=False
        )
        for seed, x in ((3, "a"), (3, "b"), (4, "c"))
    )
    assert a.returncode == b.returncode == c.returncode == 0
    ta, tb, tc = ((tmp_path / x / "trajectory.csv").read_bytes() for x in "abc")
    assert ta == tb and ta != tc
    assert a.metrics["wind"]["turbulence"] == "light"


def test_animation_of_a_run_folder(tmp_path):
    res = launch.run(duration_s=2.0, out=tmp_path / "run", plots=False, rrd=False)
    path = animate.render(res.out, fps=5.0, fmt="gif")
    assert path.name == "formation.gif" and path.stat().st_size > 10_000
    from PIL import Image

    with Image.open(path) as gif:
        assert gif.n_frames == 11  # 2 s at 5 frames per second, both ends
    assert animate.main([str(tmp_path / "nothing-here")]) == 2


def test_wind_study_names_bad_options(tmp_path, capsys):
    assert wind_study.main(["--speeds", "a,b", "--out", str(tmp_path)]) == 2
    assert "--speeds" in capsys.readouterr().err
    assert wind_study.main(["--laws", "pid", "--out", str(tmp_path)]) == 2


@pytest.mark.parametrize("module", ["compare", "chain_study", "reference", "wind_study"])
def test_a_study_whose_out_folder_cannot_be_made_says_why(module, tmp_path, capsys):
    import importlib

    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert importlib.import_module(f"analysis.{module}").main(["--out", str(blocker)]) == 2
    assert f"--out {blocker}: a file of that name is in the way" in capsys.readouterr().err
