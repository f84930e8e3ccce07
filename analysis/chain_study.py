"""How the formation error grows along a chain, against the star (the paper's topology).

    python -m analysis.chain_study --out DIR [--scenario runs/scenarios/chain_six.toml]

Flies the scenario through the SIL twice, as a chain (vehicle i follows vehicle i - 1) and
as a star (every follower follows the leader), and writes DIR/chain_study.json (each
vehicle's steady and peak slot error in both), DIR/chain_vs_star.png and the run folders.
In a chain a follower's reference is built on the vehicle ahead of it, so whatever that
vehicle is off its own slot (its lag, drag, its join-up) is passed down the chain.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib
import tomli_w

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from sil import launch, runfolder  # noqa: E402
from sil import scenario as scenario_mod

DEFAULT = scenario_mod.SCENARIO_DIR / "chain_six.toml"


def run(out: str | Path, scenario: str | Path = DEFAULT) -> dict:
    out = runfolder.make(Path(out))
    result: dict = {"scenario": str(scenario), "topologies": {}}
    for kind in ("chain", "star"):
        sc = scenario_mod.with_overrides(scenario_mod.load(scenario), topology=kind)
        path = out / f"{kind}.toml"
        path.write_bytes(tomli_w.dumps(sc.to_dict()).encode())
        res = launch.run(scenario=path, out=out / kind, plots=False)
        if res.returncode:
            raise RuntimeError(f"the {kind} flight failed: {res.error}")
        m = res.metrics
        result["topologies"][kind] = {
            "steady_error_m": m["steady_error_m"],
            "settle_time_s": m["settle_time_s"],
            "per_vehicle": m["per_vehicle"],
        }
    _figure(result, out / "chain_vs_star.png")
    (out / "chain_study.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def _figure(result: dict, path: Path) -> None:
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
    for kind, style in (("chain", "o-"), ("star", "s--")):
        rows = result["topologies"][kind]["per_vehicle"]
        v = [r["vehicle"] for r in rows]
        axs[0].plot(v, [1e3 * r["steady_slot_error_m"] for r in rows], style, label=kind)
        axs[1].plot(v, [r["peak_slot_error_m"] for r in rows], style, label=kind)
    axs[0].set_title("steady slot error (last 5 s)")
    axs[0].set_ylabel("mm")
    axs[1].set_title("peak slot error (join-up)")
    axs[1].set_ylabel("m")
    for ax in axs:
        ax.set_xlabel("vehicle (its place in the chain)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.chain_study", description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True)
    p.add_argument("--scenario", default=str(DEFAULT))
    a = p.parse_args(argv)
    try:
        r = run(a.out, a.scenario)
    except (scenario_mod.ScenarioError, runfolder.RunFolderError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{'vehicle':>8} {'chain steady':>14} {'star steady':>12} {'chain peak':>11} {'star peak':>10}")
    for c, s in zip(r["topologies"]["chain"]["per_vehicle"], r["topologies"]["star"]["per_vehicle"], strict=True):
        print(
            f"{c['vehicle']:>8} {1e3 * c['steady_slot_error_m']:>11.2f} mm {1e3 * s['steady_slot_error_m']:>9.2f} mm "
            f"{c['peak_slot_error_m']:>9.3f} m {s['peak_slot_error_m']:>8.3f} m"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
