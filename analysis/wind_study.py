"""The formation in constant wind (the paper's Fig. 8), for each position law.

    python -m analysis.wind_study --speeds 0,2,4 --out DIR [--laws paper,tracking,integral]
                                  [--from-deg 0] [--turbulence light]

A sweep (analysis/sweep.py; runs/sweeps/wind_study.toml is the same as a file) of the
scenario through the SIL at each wind speed and with each law, plus its plot: writes
DIR/fig8.png (I_a(t) per speed, one panel per law), DIR/wind_study.json (steady error and
settle time per law per speed), and the sweep's results.csv and run folders. The wind blows from `--from-deg`
(clockwise from north; default 0: from the north, across the formation's eastward path).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from analysis import sweep, sweep_spec  # noqa: E402
from bridge import trajectory  # noqa: E402
from controllers import registry  # noqa: E402
from controllers.registry import PROJECT_LAWS as LAWS  # noqa: E402
from sil import scenario as scenario_mod


def sweep_table(
    speeds=(0.0, 2.0, 4.0),
    laws=LAWS,
    from_deg: float = 0.0,
    turbulence: str | None = None,
    scenario: str | Path | None = None,
    duration_s: float | None = None,
    seed: int | None = None,
) -> dict:
    """The study as a sweep file's table (runs/sweeps/wind_study.toml is the default one)."""
    scen = Path(scenario) if scenario else scenario_mod.DEFAULT_SCENARIO
    grid: dict = {"law": list(laws), "wind.speed_m_s": [float(v) for v in speeds], "wind.from_deg": [float(from_deg)]}
    if turbulence:
        grid["wind.turbulence"] = [turbulence]
    if duration_s is not None:
        grid["duration_s"] = [float(duration_s)]
    return {
        "scenario": str(scen.resolve()),
        "seed": scenario_mod.load(scen).seed if seed is None else seed,
        "grid": grid,
    }


def run(
    out: str | Path,
    speeds=(0.0, 2.0, 4.0),
    laws=LAWS,
    from_deg: float = 0.0,
    turbulence: str | None = None,
    scenario: str | Path | None = None,
    duration_s: float | None = None,
    seed: int | None = None,
    workers: int | None = None,
) -> dict:
    """Fly the study as a sweep (analysis/sweep.py) into out/ and draw Fig. 8 from its flights."""
    out = Path(out)
    sw = sweep_spec.from_dict(sweep_table(speeds, laws, from_deg, turbulence, scenario, duration_s, seed), "wind study")
    sweep.run(sw, out, workers=workers, keep=True, quiet=True)
    rows = {
        (dict(r["values"])["law"], dict(r["values"])["wind.speed_m_s"]): r
        for r in (json.loads(line) for line in (out / "results.jsonl").read_text().splitlines())
    }
    results: dict = {"from_deg": from_deg, "turbulence": turbulence or "none", "laws": {}}
    curves: dict = {}
    for law in laws:
        results["laws"][law] = {}
        for v in speeds:
            r = rows[(law, float(v))]
            if r["error"]:
                raise RuntimeError(f"the flight of {law} in {v:g} m/s failed: {r['error']}")
            m = r["metrics"]
            folder = out / "flights" / r["key"]
            results["laws"][law][f"{v:g}"] = {
                "steady_error_m": m["steady_error_m"],
                "settle_time_s": m["settle_time_s"],
                "max_tilt_deg": m["max_tilt_deg"],
                "run": f"flights/{r['key']}",
            }
            curves[(law, v)] = trajectory.formation_error(trajectory.read(folder / "trajectory.csv"))
    results["settle_band_m"] = m["settle_band_m"]
    _figure(curves, laws, speeds, out / "fig8.png", m["settle_band_m"], turbulence)
    (out / "wind_study.json").write_text(json.dumps(results, indent=2) + "\n")
    return results


def _figure(curves, laws, speeds, path: Path, band: float, turbulence) -> None:
    fig, axs = plt.subplots(1, len(laws), figsize=(4.6 * len(laws), 3.8), sharey=True, squeeze=False)
    for ax, law in zip(axs[0], laws, strict=True):
        for v in speeds:
            t, ia = curves[(law, v)]
            ax.plot(t, ia, lw=1.2, label=f"wind {v:g} m/s")
        ax.axhline(band, color="gray", ls=":", lw=1)
        ax.set_yscale("log")
        ax.set_ylim(bottom=1e-4)  # trajectory.csv resolves 1e-6 m; below 0.1 mm is flat
        ax.set_title(f"law {law}")
        ax.set_xlabel("t, s")
        ax.grid(alpha=0.3, which="both")
    axs[0][0].set_ylabel("$I_a$, m")
    axs[0][0].legend(fontsize=8)
    title = "Fig. 8: formation error in constant wind"
    fig.suptitle(title + (f", {turbulence} turbulence" if turbulence and turbulence != "none" else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _floats(text: str, what: str) -> list[float]:
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise scenario_mod.ScenarioError(f"{what} must be comma-separated numbers, got {text!r}") from None
    if not vals or any(v < 0 for v in vals):
        raise scenario_mod.ScenarioError(f"{what} must be non-negative speeds in m/s, got {text!r}")
    return vals


def _is_law(spec: str) -> bool:
    try:
        registry.resolve(spec)
    except registry.LawError:
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.wind_study", description="Fig. 8: formation error in wind.")
    p.add_argument("--speeds", default="0,2,4", help="wind speeds, m/s, comma-separated")
    p.add_argument("--laws", default=",".join(LAWS), help="position laws, comma-separated")
    p.add_argument("--from-deg", type=float, default=0.0, help="direction the wind blows from, deg from north")
    p.add_argument("--turbulence", choices=("none", "light", "moderate", "severe"), default=None)
    p.add_argument("--scenario", default=None)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--out", required=True)
    a = p.parse_args(argv)
    try:
        speeds = _floats(a.speeds, "--speeds")
        laws = [x for x in a.laws.split(",") if x]
        bad = [x for x in laws if not _is_law(x)]
        if bad:
            raise scenario_mod.ScenarioError(
                f"--laws: {bad[0]!r} is not a law (the laws are {', '.join(registry.names())}, or module:Class)"
            )
        r = run(a.out, speeds, laws, a.from_deg, a.turbulence, a.scenario, a.duration, a.seed)
    except (scenario_mod.ScenarioError, sweep_spec.SweepError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{'law':10} " + " ".join(f"{'wind ' + format(v, 'g') + ' m/s':>24}" for v in speeds))
    for law, rows in r["laws"].items():
        cells = []
        for v in speeds:
            row = rows[f"{v:g}"]
            st = "never" if row["settle_time_s"] is None else f"{row['settle_time_s']:.1f} s"
            cells.append(f"{row['steady_error_m']:>10.4f} m / {st:>8}")
        print(f"{law:10} " + " ".join(f"{c:>24}" for c in cells))
    print(f"(steady error / settle time; figure and JSON in {a.out})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
