"""Where the project's shipped scenarios sit: runs/scenarios/, package data beside the
packages (in a checkout and in a wheel alike).

Found by path, not by importing `runs`: a working directory's own runs/ folder (where run
folders go) would shadow that package under an editable install.
"""

from pathlib import Path

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "runs" / "scenarios"
DEFAULT_SCENARIO = SCENARIO_DIR / "paper_triangle.toml"
