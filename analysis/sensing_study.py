"""The paper's triangle on each sensor profile, and the EKF's consistency over many flights.

    python -m analysis.sensing_study --seeds 5 --nees-flights 20 --out DIR

Flies the scenario (default the paper's triangle) through the SIL:
- with each profile (truth, mocap, rtk, gnss) for `seeds` seeds: the true steady error
  (I_a, Eq. 32, and each vehicle's), and the estimates' error (`estimation_error_rms_m`);
- on one profile (default gnss) for `nees_flights` seeds: the position NEES of every
  vehicle at every whole second. At each such time the mean over the N flights of a
  consistent filter lies in the chi-square band chi2(3 N)/N with 95 % probability; the
  study reports the mean over all times and vehicles, and the share of (time, vehicle)
  points inside the band.
Writes DIR/sensing_study.json and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from controllers.sensors import SensorsConfig
from sil import launch, metrics
from sil import scenario as scenario_mod

PROFILES = ("truth", "mocap", "rtk", "gnss")


def _fly(sc, folder: Path) -> dict:
    res = launch.run(scenario=sc, out=folder, plots=False, tlog=False, quiet=True)
    if res.returncode != 0:
        raise RuntimeError(f"{sc.name} seed {sc.seed} ({sc.sensors.profile}): {res.error}")
    return json.loads((folder / "metrics.json").read_text())


def _scenario(base, profile: str, seed: int):
    estimator = "ekf" if profile != "truth" else "truth"
    return scenario_mod.from_dict(
        {**replace(base, seed=seed, sensors=SensorsConfig(profile)).to_dict(), "estimator": {"name": estimator}}
    )


def profiles(base, seeds: int, work: Path) -> list[dict]:
    """One row per profile: the means (and the worst) over the seeds."""
    rows = []
    for profile in PROFILES:
        got = [_fly(_scenario(base, profile, s), work / f"{profile}-{s}") for s in range(seeds)]
        steady = [m["steady_error_m"] for m in got]
        per_vehicle = [r["steady_slot_error_m"] for m in got for r in m["per_vehicle"]]
        est = [m.get("estimation_error_rms_m") for m in got]
        rows.append(
            {
                "profile": profile,
                "flights": seeds,
                "steady_error_m_mean": float(np.mean(steady)),
                "steady_error_m_max": float(np.max(steady)),
                "steady_slot_error_m_mean": float(np.mean(per_vehicle)),
                "estimation_error_rms_m_mean": None
                if est[0] is None
                else float(np.mean([e for e in est if e is not None])),
                "nees_mean": None if est[0] is None else float(np.mean([m["nees"]["mean"] for m in got])),
                "crashes": sum(len(m["crashes"]) for m in got),
            }
        )
    return rows


def nees(base, profile: str, flights: int, work: Path) -> dict:
    """The Monte Carlo NEES test over `flights` seeds (every vehicle, every whole second >= 1 s)."""
    series = []  # [flight][vehicle] -> NEES at 0, 1, 2, ... s
    for s in range(flights):
        m = _fly(_scenario(base, profile, s), work / f"nees-{profile}-{s}")
        series.append([r["nees_at_s"] for r in m["per_vehicle"]])
    a = np.array(series)  # (flights, vehicles, seconds)
    mean = a[:, :, 1:].mean(axis=0)  # from 1 s: the first second is the filter's start
    lo, hi = metrics.nees_band(flights)
    inside = float(np.mean((mean >= lo) & (mean <= hi)))
    return {
        "profile": profile,
        "flights": flights,
        "dof": metrics.NEES_DOF,
        "band_95": [lo, hi],
        "average_nees": float(mean.mean()),
        "inside_band_fraction": inside,
        "per_vehicle_average": [float(x) for x in mean.mean(axis=1)],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.sensing_study", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default=None, help="a scenario file or shipped name (default: the paper's triangle)")
    p.add_argument("--seeds", type=int, default=5, help="flights per profile for the table (0: no table)")
    p.add_argument("--nees-flights", type=int, default=20, help="flights of the NEES test (0: none)")
    p.add_argument("--nees-profile", default="gnss", choices=PROFILES[1:])
    p.add_argument("--out", default=None, help="where sensing_study.json goes (default: a temporary folder)")
    a = p.parse_args(argv)
    base = scenario_mod.load(a.scenario or scenario_mod.DEFAULT_SCENARIO)
    out = Path(a.out or tempfile.mkdtemp(prefix="sensing_study-"))
    out.mkdir(parents=True, exist_ok=True)
    from analysis import bench

    result: dict = {"scenario": base.name, "machine": bench.machine_line(bench.machine())}
    with tempfile.TemporaryDirectory(prefix="sensing-") as tmp:
        if a.seeds:
            result["profiles"] = profiles(base, a.seeds, Path(tmp))
            print(
                "| profile | flights | I_a steady (m), mean / worst | slot error (m), mean | estimate rms (m) | mean NEES |"
            )
            print("|---|---|---|---|---|---|")
            for r in result["profiles"]:
                est = "-" if r["estimation_error_rms_m_mean"] is None else f"{r['estimation_error_rms_m_mean']:.4f}"
                nm = "-" if r["nees_mean"] is None else f"{r['nees_mean']:.2f}"
                print(
                    f"| {r['profile']} | {r['flights']} | {r['steady_error_m_mean']:.4f} / {r['steady_error_m_max']:.4f}"
                    f" | {r['steady_slot_error_m_mean']:.4f} | {est} | {nm} |"
                )
        if a.nees_flights:
            result["nees"] = n = nees(base, a.nees_profile, a.nees_flights, Path(tmp))
            print(
                f"NEES on {n['profile']} over {n['flights']} flights: average {n['average_nees']:.2f} "
                f"(95 % band {n['band_95'][0]:.2f}..{n['band_95'][1]:.2f}); "
                f"{100 * n['inside_band_fraction']:.0f} % of (time, vehicle) points inside"
            )
    (out / "sensing_study.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out / 'sensing_study.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
