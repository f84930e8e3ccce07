"""A non-editable install: the wheel built from this checkout, installed into a fresh venv and
run from another folder, flies the default triangle, finds every shipped scenario by name and
every airframe. Offline: the venv sees this environment's dependencies
(--system-site-packages) and installs the wheel alone (--no-deps --no-index)."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tests.conftest import children_of

ROOT = Path(__file__).resolve().parents[1]
SOURCES = (
    "pyproject.toml",
    "setup.py",
    "README.md",
    "aircraft",
    "bridge",
    "controllers",
    "nodes",
    "sil",
    "analysis",
    "formation_sil",
    "runs/__init__.py",
    "runs/scenarios",
    "runs/sweeps",
)


def _copy_sources(to: Path) -> None:
    """What the wheel is built from, without this checkout's run folders and caches."""
    for name in SOURCES:
        src, dst = ROOT / name, to / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            # no compiled module of this checkout's: the wheel builds its own
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.so"))
        else:
            shutil.copy2(src, dst)


@pytest.mark.flight
def test_a_wheel_in_a_fresh_venv_flies_from_another_folder(tmp_path):
    src, dist, venv, elsewhere = (tmp_path / n for n in ("src", "dist", "venv", "elsewhere"))
    _copy_sources(src)
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-q",
            "-w",
            str(dist),
            str(src),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = dist.glob("formation_sil-*.whl")
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True, timeout=120)
    py = str(venv / "bin" / "python")
    subprocess.run(
        [py, "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(wheel)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}

    def run(*args, timeout=300):
        return subprocess.run([py, *args], cwd=elsewhere, env=env, capture_output=True, text=True, timeout=timeout)

    where = run(
        "-c",
        "import json, aircraft, bridge, controllers, nodes, sil, analysis, formation_sil, runs; "
        "print(json.dumps([m.__file__ for m in (aircraft, bridge, controllers, nodes, sil, analysis, "
        "formation_sil, runs)]))",
    )
    assert where.returncode == 0, where.stderr
    assert all(str(venv) in f for f in json.loads(where.stdout)), where.stdout  # the wheel's, not the checkout's
    compiled = run(
        "-c",
        "from bridge import compiled, mavlink_io; from controllers import kernels, _kernels; "
        "print(compiled.wire, mavlink_io._wire_frame, _kernels.__file__, kernels.cascade, kernels.rotor_residual)",
    )
    if shutil.which((sysconfig.get_config_var("CC") or "cc").split()[0]):  # built where a compiler is
        assert compiled.returncode == 0, compiled.stderr
        assert compiled.stdout.count(str(venv)) == 2, compiled.stdout  # both compiled modules, the wheel's
        assert "built-in function frame" in compiled.stdout and "built-in function cascade" in compiled.stdout
    res = run("-m", "bridge.launch", "--vehicles", "3", "--no-plots")
    assert res.returncode == 0, res.stdout + res.stderr
    (folder,) = (elsewhere / "runs").glob("paper_triangle-*")
    m = json.loads((folder / "metrics.json").read_text())
    assert m["complete"] and m["flown_s"] == 20.0 and m["steady_error_m"] < 0.02
    res = run(
        "-m",
        "bridge.launch",
        "--scenario",
        "diamond_circle",
        "--duration",
        "2",
        "--vehicle",
        "iris",
        "--no-plots",
        "--no-rrd",
        "--out",
        "diamond",
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert json.loads((elsewhere / "diamond" / "metrics.json").read_text())["airframes"] == ["iris"] * 4
    every = run(
        "-c",
        "from aircraft import model; from sil import scenario; "
        "[scenario.load(n) for n in scenario.shipped()]; [model.load(a) for a in model.airframes()]; "
        "print(len(scenario.shipped()), ' '.join(model.airframes()))",
    )
    assert every.returncode == 0, every.stderr
    count, airframes = every.stdout.split(" ", 1)
    assert int(count) == len(list((ROOT / "runs" / "scenarios").glob("*.toml")))
    assert airframes.split() == sorted(p.name for p in (ROOT / "aircraft").iterdir() if (p / "control.toml").is_file())
    front = run(
        "-c",
        "import formation_sil as fs; r = fs.fly(fs.Scenario.load('v_five').replace({'duration_s': 2.0}), "
        "out='front'); print(r.metrics['vehicles'], r.error)",
    )
    assert front.returncode == 0 and front.stdout.split() == ["5", "None"], front.stdout + front.stderr
    assert not children_of(os.getpid())
