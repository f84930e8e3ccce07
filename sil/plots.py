"""The paper's figures from a trajectory.csv: Fig. 6 (time response), Fig. 7 (x-y), I_a."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from bridge import trajectory  # noqa: E402
from sil import metrics  # noqa: E402

AXES = (
    ("x_east_m", "xd_east_m", "x (east), m"),
    ("y_north_m", "yd_north_m", "y (north), m"),
    ("z_up_m", "zd_up_m", "z (up), m"),
)
RESPONSE_COLUMNS = 6  # vehicles Fig. 6 shows at most: a column each (100 columns took 48 s and 3.8 MB)
LEGEND_VEHICLES = 10  # vehicles named one by one in a legend; a larger fleet's followers share one colour


def shown_vehicles(traj: dict, limit: int = RESPONSE_COLUMNS) -> list[int]:
    """The vehicles a per-vehicle figure shows, in order: all of them up to `limit`; beyond,
    the leader and the limit - 1 followers furthest from their slots at the end."""
    final = {int(v): float(traj["slot_error_m"][traj["vehicle"] == v][-1]) for v in np.unique(traj["vehicle"])}
    return metrics.furthest_from_slots(final, limit)


def time_response(traj: dict, path: Path, reference: dict | None = None, title: str = "") -> None:
    """Fig. 6: commands solid red, SIL dashed black, reference (if given) dashed blue; a
    column per vehicle, for the vehicles shown_vehicles() picks (the title says which)."""
    everyone = np.unique(traj["vehicle"]).astype(int)
    vehicles = shown_vehicles(traj)
    if len(vehicles) < len(everyone):
        picked = (
            f"vehicles {', '.join(map(str, vehicles))} of {len(everyone)}: the leader and the "
            f"{len(vehicles) - 1} followers furthest from their slots at the end"
        )
        title = f"{title}\n{picked}" if title else picked
    fig, axs = plt.subplots(3, len(vehicles), figsize=(3.6 * len(vehicles), 7.5), sharex=True, squeeze=False)
    for col, v in enumerate(vehicles):
        sel = traj["vehicle"] == v
        for row, (pos, cmd, label) in enumerate(AXES):
            ax = axs[row][col]
            ax.plot(traj["t_s"][sel], traj[cmd][sel], "r-", lw=1.2, label="command $r_d$")
            ax.plot(traj["t_s"][sel], traj[pos][sel], "k--", lw=1.2, label="SIL")
            if reference is not None:
                rs = reference["vehicle"] == v
                ax.plot(reference["t_s"][rs], reference[pos][rs], "b--", lw=1.0, label="reference")
            if col == 0:
                ax.set_ylabel(label)
            if row == 0:
                ax.set_title(f"vehicle {v}" + (" (leader)" if v == 1 else ""))
            ax.grid(alpha=0.3)
        axs[2][col].set_xlabel("t, s")
    axs[0][0].legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def xy(traj: dict, path: Path, formation=None, shapes_every_s: float | None = None) -> None:
    """Fig. 7: each vehicle's track on the x-y plane; with the scenario's formation, the
    leader's reference path (dashed) and the formation's shape as flown at intervals."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    t_all = np.unique(traj["t_s"])
    if formation is not None and len(t_all):
        ref = np.array([formation.leader(float(t)).r for t in t_all])
        ax.plot(ref[:, 0], ref[:, 1], ls="--", color="0.55", lw=1.0, label="reference path")
        every = shapes_every_s or max(1.0, float(t_all[-1]) / 6.0)
        for t in np.arange(0.0, float(t_all[-1]) + 1e-9, every):
            k = t_all[np.argmin(np.abs(t_all - t))]
            at = traj["t_s"] == k
            pts = np.column_stack([traj["x_east_m"][at], traj["y_north_m"][at]])
            # the shape as flown: each vehicle joined to the leader, one artist for them all
            # (an artist a segment took a second of a 100-vehicle run's figures)
            ax.add_collection(
                LineCollection([(pts[0], p) for p in pts[1:]], colors="0.3", linewidths=0.6, alpha=0.6),
                autolim=True,
            )
    vehicles = np.unique(traj["vehicle"]).astype(int)
    ends: dict = {}  # each vehicle's last point, one marker artist a colour
    for color, sel in _tracks(ax, traj, "x_east_m", "y_north_m", vehicles, lw=1.5):
        ends.setdefault(color, []).append((traj["x_east_m"][sel][-1], traj["y_north_m"][sel][-1]))
    for color, pts in ends.items():
        xs, ys = zip(*pts, strict=True)
        ax.plot(xs, ys, "o", ls="none", color=color, ms=6 if len(vehicles) <= LEGEND_VEHICLES else 3)
    ax.set_xlabel("x (east), m")
    ax.set_ylabel("y (north), m")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _tracks(ax, traj: dict, x: str, y: str, vehicles, lw: float) -> list:
    """Each vehicle's line of columns x against y, styled by _vehicle_style; the followers of
    a fleet past LEGEND_VEHICLES, which share one style, drawn as one artist (a line each
    took most of a 100-vehicle figure's time). Returns (colour, rows) of each vehicle."""
    drawn, shared, color = [], [], None
    for v in vehicles:
        sel = traj["vehicle"] == v
        style = _vehicle_style(v, vehicles, lw)
        if len(vehicles) > LEGEND_VEHICLES and v != vehicles[0]:
            shared.append(np.column_stack([traj[x][sel], traj[y][sel]]))
            drawn.append((style["color"], sel))
            color = style
            continue
        (line,) = ax.plot(traj[x][sel], traj[y][sel], **style)
        drawn.append((line.get_color(), sel))
    if color is not None:
        ax.add_collection(
            LineCollection(
                shared,
                colors=color["color"],
                linewidths=color["lw"],
                alpha=color["alpha"],
                label=f"vehicles {vehicles[1]}-{vehicles[-1]}",
            ),
            autolim=True,
        )
        ax.autoscale_view()
    return drawn


def _vehicle_style(v: int, vehicles, lw: float) -> dict:
    """A vehicle's line: its own colour and legend entry in a small fleet; in a larger one the
    leader black and every follower one colour, under a single legend entry."""
    if len(vehicles) <= LEGEND_VEHICLES:
        return {"lw": lw, "label": f"vehicle {v}"}
    if v == vehicles[0]:
        return {"lw": lw, "color": "k", "label": f"vehicle {v} (leader)", "zorder": 3}
    first = v == vehicles[1]
    return {
        "lw": lw * 0.6,
        "color": "tab:blue",
        "alpha": 0.5,
        "label": f"vehicles {vehicles[1]}-{vehicles[-1]}" if first else None,
    }


def formation_error(curves: dict[str, tuple[np.ndarray, np.ndarray]], path: Path, band_m: float | None = None) -> None:
    """I_a(t) (Eq. 32), one curve per label (Fig. 8 when the labels are wind speeds)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, (t, ia) in curves.items():
        ax.plot(t, ia, lw=1.3, label=label)
    if band_m:
        ax.axhline(band_m, color="gray", ls=":", lw=1, label=f"settle band {band_m} m")
    ax.set_xlabel("t, s")
    ax.set_ylabel("$I_a$, m")
    ax.set_yscale("log")
    ax.set_ylim(bottom=1e-4)  # trajectory.csv resolves 1e-6 m; below 0.1 mm is flat
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def slot_errors(traj: dict, path: Path, events=(), band_m: float | None = None) -> None:
    """Each vehicle's slot error and I_a (Eq. 32) against time, the scenario's events marked."""
    fig, ax = plt.subplots(figsize=(8, 4.2))
    t, ia = trajectory.formation_error(traj)
    ax.plot(t, ia, color="k", lw=1.4, label="$I_a$")
    vehicles = np.unique(traj["vehicle"]).astype(int)
    _tracks(ax, traj, "t_s", "slot_error_m", vehicles, lw=0.9)
    for e in events:
        ax.axvline(e["t_s"], color="tab:red", ls="--", lw=0.9)
        ax.text(
            e["t_s"], 1.0, f" {e['event']}", color="tab:red", fontsize=7, va="top", transform=ax.get_xaxis_transform()
        )
    if band_m:
        ax.axhline(band_m, color="gray", ls=":", lw=1, label=f"settle band {band_m} m")
    ax.set_xlabel("t, s")
    ax.set_ylabel("slot error, m")
    ax.set_yscale("log")
    ax.set_ylim(bottom=1e-4)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def estimate_xy(traj: dict, path: Path) -> bool:
    """With sensors: each vehicle's true track (solid) and its own estimate of it (dotted),
    on the x-y plane, and |estimated - true position| over time; False (no figure) when no
    vehicle made an estimate (the truth profile)."""
    if "xe_east_m" not in traj or not np.any(np.isfinite(traj["xe_east_m"])):
        return False
    fig, (ax, ax_err) = plt.subplots(2, 1, figsize=(8, 7.5), gridspec_kw={"height_ratios": [3, 2]})
    vehicles = shown_vehicles(traj, LEGEND_VEHICLES)
    for v in vehicles:
        sel = (traj["vehicle"] == v) & np.isfinite(traj["xe_east_m"])
        (line,) = ax.plot(traj["x_east_m"][sel], traj["y_north_m"][sel], lw=1.4, label=f"vehicle {v}, true")
        ax.plot(
            traj["xe_east_m"][sel], traj["ye_north_m"][sel], ":", lw=1.4, color=line.get_color(), label="its estimate"
        )
        err = np.sqrt(
            (traj["xe_east_m"][sel] - traj["x_east_m"][sel]) ** 2
            + (traj["ye_north_m"][sel] - traj["y_north_m"][sel]) ** 2
            + (traj["ze_up_m"][sel] - traj["z_up_m"][sel]) ** 2
        )
        ax_err.plot(traj["t_s"][sel], err, lw=1.0, color=line.get_color(), label=f"vehicle {v}")
    ax.set_xlabel("x (east), m")
    ax.set_ylabel("y (north), m")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("true tracks (solid) and the vehicles' estimates (dotted)")
    ax_err.set_xlabel("t, s")
    ax_err.set_ylabel("|estimate - truth|, m")
    ax_err.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


FIGURES = ("time_response.png", "xy.png", "formation_error.png", "estimate_xy.png")  # run_folder's, in its order


def run_folder(
    run: Path,
    traj: dict | None = None,
    band_m: float | None = None,
    formation=None,
    events=(),
    only: tuple[str, ...] = FIGURES,
) -> None:
    """The run folder's figures: time_response.png (Fig. 6), xy.png (Fig. 7),
    formation_error.png (each vehicle's slot error and I_a, events marked) and, with
    sensors, estimate_xy.png (true against estimated tracks); `only`: those of FIGURES."""
    unknown = set(only) - set(FIGURES)
    if unknown:
        raise ValueError(f"no figure named {', '.join(sorted(unknown))}: the run folder's are {', '.join(FIGURES)}")
    traj = traj if traj is not None else trajectory.read(run / "trajectory.csv")
    if "time_response.png" in only:
        time_response(traj, run / "time_response.png")
    if "xy.png" in only:
        xy(traj, run / "xy.png", formation)
    if "formation_error.png" in only:
        slot_errors(traj, run / "formation_error.png", events, band_m)
    if "estimate_xy.png" in only:
        estimate_xy(traj, run / "estimate_xy.png")


def redraw(run: Path) -> list[Path]:
    """Draw a finished run folder's figures again, from its trajectory.csv and scenario.toml;
    the figures written."""
    from sil import runfolder
    from sil import scenario as scenario_mod

    run = Path(run)
    for name in ("trajectory.csv", "scenario.toml"):
        if not (run / name).is_file():
            raise scenario_mod.ScenarioError(f"{run} is not a run folder: it has no {name}")
    sc = scenario_mod.load(run / "scenario.toml")
    run_folder(run, band_m=sc.settle_band_m, formation=sc.formation_model, events=runfolder.scenario_events(sc))
    return [run / n for n in FIGURES if (run / n).exists()]


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys

    from sil import scenario as scenario_mod

    p = argparse.ArgumentParser(prog="python -m analysis.plots", description="Redraw a run folder's figures.")
    p.add_argument("run", help="a run folder (trajectory.csv and scenario.toml)")
    a = p.parse_args(argv)
    try:
        for path in redraw(Path(a.run)):
            print(path)
    except scenario_mod.ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
