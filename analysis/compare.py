"""The SIL against the analytical reference model (the paper's Fig. 6).

    python -m analysis.compare --out DIR

Flies the same scenario through the SIL (JSBSim, processes, UDP, MAVLink) and through the
analytical model of the paper's "Analytical Modeling" section, and writes
DIR/time_response.png (commands solid red, SIL dashed black, reference dashed blue, per
axis per vehicle), DIR/comparison.json (largest position difference per vehicle,
`max_deviation_m`) and both runs' trajectories. What separates the two is what the
analytical model leaves out: the 20 ms motor lag and the body drag.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from aircraft import model as aircraft_model
from analysis import reference
from bridge import trajectory
from controllers import registry
from sil import launch, plots, runfolder
from sil import scenario as scenario_mod

BOUND_M = 0.05


def deviation(sil: dict, ref: dict) -> dict[int, tuple[float, float]]:
    """Per vehicle: (largest ||r_sil - r_ref|| in m, time of it in s) at the common samples."""
    out = {}
    for v in np.unique(sil["vehicle"]).astype(int):
        a, b = sil["vehicle"] == v, ref["vehicle"] == v
        ka = dict(zip(np.round(sil["t_s"][a] * 1e6).astype(np.int64).tolist(), np.flatnonzero(a), strict=True))
        kb = dict(zip(np.round(ref["t_s"][b] * 1e6).astype(np.int64).tolist(), np.flatnonzero(b), strict=True))
        common = sorted(set(ka) & set(kb))
        ia, ib = [ka[k] for k in common], [kb[k] for k in common]
        d = np.sqrt(sum((sil[c][ia] - ref[c][ib]) ** 2 for c in ("x_east_m", "y_north_m", "z_up_m")))
        j = int(np.argmax(d))
        out[int(v)] = (float(d[j]), common[j] / 1e6)
    return out


def run(
    out: str | Path,
    scenario: str | Path | None = None,
    law: str = "tracking",
    vehicles: int | None = None,
    wind_speed: float | None = None,
    sil_run: str | Path | None = None,
) -> dict:
    """Compare a SIL flight with the reference; sil_run: an existing run folder to use
    (its scenario.toml decides the flight), else the SIL flies the scenario into OUT/sil."""
    out = runfolder.make(Path(out))
    if sil_run is None:
        sil_run = out / "sil"
        # as the command line flies it (a pack per CPU unless a mesh, warm): the same flight as in pairs
        res = launch.run(
            scenario=scenario,
            law=law,
            vehicles=vehicles,
            wind_speed=wind_speed,
            out=sil_run,
            plots=False,
            pack=None,
            warm_start=True,
        )
        if res.returncode:
            raise RuntimeError(f"the SIL flight failed: {res.error}")
    sil_run = Path(sil_run)
    sil_metrics = json.loads((sil_run / "metrics.json").read_text())
    sc = scenario_mod.load(sil_run / "scenario.toml")
    law = sc.law
    rows: list[str] = []
    ref_metrics = reference.fly(sc, rows=rows)
    width = aircraft_model.most_rotors(sc.airframes)
    (out / "reference_trajectory.csv").write_text(trajectory.header(width) + "".join(rows))
    sil = trajectory.read(sil_run / "trajectory.csv")
    ref = trajectory.read_lines(rows, width)
    dev = deviation(sil, ref)
    # Attribution: the same reference with the vehicle's drag added. What is left between it
    # and the SIL is the motor lag (and discretisation).
    drag_rows: list[str] = []
    reference.fly(sc, rows=drag_rows, drag=True)
    ref_drag = trajectory.read_lines(drag_rows, width)
    dev_drag = deviation(sil, ref_drag)
    dev_drag_only = deviation(ref_drag, ref)
    plots.time_response(
        sil,
        out / "time_response.png",
        reference=ref,
        title=f"Fig. 6: SIL (black) against the analytical model (blue), law {law}",
    )
    result = {
        "law": law,
        "vehicles": sc.vehicles,
        "wind_m_s": sc.wind.speed_m_s,
        "bound_m": BOUND_M,
        "max_deviation_m": {str(v): d for v, (d, _) in dev.items()},
        "max_deviation_at_s": {str(v): t for v, (_, t) in dev.items()},
        "within_bound": all(d < BOUND_M for d, _ in dev.values()),
        "attribution": {
            "drag_m": {str(v): d for v, (d, _) in dev_drag_only.items()},
            "sil_vs_reference_with_drag_m": {str(v): d for v, (d, _) in dev_drag.items()},
            "note": "drag_m: the analytical model with and without the vehicle's drag; what remains against "
            "the model with drag is the 20 ms motor lag and discretisation",
        },
        "sil": {k: sil_metrics[k] for k in ("steady_error_m", "settle_time_s", "max_tilt_deg")},
        "reference": {k: ref_metrics[k] for k in ("steady_error_m", "settle_time_s", "max_tilt_deg")},
    }
    (out / "comparison.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.compare", description="SIL against the analytical model.")
    p.add_argument("--out", required=True)
    p.add_argument("--scenario", default=None)
    p.add_argument(
        "--law",
        default="tracking",
        metavar="LAW",
        help=f"position law: {', '.join(registry.names())}, or module:Class (default tracking)",
    )
    p.add_argument("--vehicles", type=int, default=None)
    a = p.parse_args(argv)
    try:
        r = run(a.out, a.scenario, a.law, a.vehicles)
    except (scenario_mod.ScenarioError, runfolder.RunFolderError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for v, d in r["max_deviation_m"].items():
        print(f"vehicle {v}: largest SIL-reference difference {d:.4f} m at t = {r['max_deviation_at_s'][v]:.2f} s")
    att = r["attribution"]
    for v in r["max_deviation_m"]:
        print(
            f"  of which drag {att['drag_m'][v]:.4f} m; against the model with drag "
            f"{att['sil_vs_reference_with_drag_m'][v]:.4f} m (motor lag)"
        )
    print(f"bound {BOUND_M} m: {'kept' if r['within_bound'] else 'EXCEEDED'} -> {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
