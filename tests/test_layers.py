"""The house in layers: imports run one way down (import-linter's contracts in
pyproject.toml), and no two modules import each other."""

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("formation_sil", "analysis", "sil", "nodes", "controllers", "aircraft", "bridge", "runs")


def _lint_imports(cwd: Path) -> subprocess.CompletedProcess:
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    return subprocess.run([exe, "--no-cache"], capture_output=True, text=True, timeout=300, cwd=cwd)


def test_the_layer_and_pure_core_contracts_are_kept():
    res = _lint_imports(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Contracts: 2 kept, 0 broken." in res.stdout


def test_no_two_modules_import_each_other():
    """Neither directly nor round a longer loop: no module's imports lead back to it."""
    graph = grimp.build_graph(*PACKAGES)
    loops = sorted(
        (a, b)
        for a in graph.modules
        for b in graph.find_modules_directly_imported_by(a)
        if b != a and graph.chain_exists(importer=b, imported=a)
    )
    assert loops == []


@pytest.mark.parametrize(
    "source,target", [("controllers/step.py", "nodes.controller"), ("controllers/paths.py", "socket")]
)
def test_an_import_against_the_layers_breaks_a_contract(tmp_path, source, target):
    """The contracts are not vacuous: one import up (or of a socket) in the core is refused."""
    copy = tmp_path / "tree"
    shutil.copytree(
        ROOT, copy, ignore=shutil.ignore_patterns(".git", "runs", "docs", "tests", "*.egg-info", "__pycache__")
    )
    shutil.copytree(ROOT / "runs", copy / "runs", ignore=shutil.ignore_patterns("*-*"))
    f = copy / source
    f.write_text(f.read_text() + f"\nimport {target}  # noqa\n")
    env_path = str(copy)
    res = subprocess.run(
        [shutil.which("lint-imports") or "lint-imports", "--no-cache"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=copy,
        env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"},
    )
    assert res.returncode == 1, res.stdout + res.stderr
    assert "broken" in res.stdout and f"-> {target}" in res.stdout
