"""Turn a run folder into an animation of the formation.

    python -m analysis.animate RUN_DIR [--fps 10] [--format gif|mp4]

Top view (x east, y north) with each vehicle's trail and its desired slot r_rd(t) + rho_d
drawn as a ring, and the altitudes against time below. Writes RUN_DIR/formation.gif, or
.mp4 where ffmpeg is installed and asked for.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

from bridge import trajectory  # noqa: E402
from sil import scenario as scenario_mod


def render(run: str | Path, fps: float = 10.0, fmt: str = "gif", trail_s: float = 4.0) -> Path:
    run = Path(run)
    if not (run / "trajectory.csv").exists():
        raise FileNotFoundError(f"{run} has no trajectory.csv: is it a run folder?")
    traj = trajectory.read(run / "trajectory.csv")
    sc = scenario_mod.load(run / "scenario.toml") if (run / "scenario.toml").exists() else scenario_mod.Scenario()
    vehicles = np.unique(traj["vehicle"]).astype(int)
    if len(vehicles) == 0:
        raise ValueError(f"{run}/trajectory.csv holds no rows")
    per = {v: {c: traj[c][traj["vehicle"] == v] for c in ("t_s", "x_east_m", "y_north_m", "z_up_m")} for v in vehicles}
    t_all = per[vehicles[0]]["t_s"]
    step = max(1, int(round(sc.control_rate_hz / fps)))
    frames = list(range(0, len(t_all), step))
    fig, (ax, az) = plt.subplots(2, 1, figsize=(8, 6.5), gridspec_kw={"height_ratios": [3, 1]})
    xs = np.concatenate([per[v]["x_east_m"] for v in vehicles])
    ys = np.concatenate([per[v]["y_north_m"] for v in vehicles])
    ax.set_xlim(xs.min() - 1, xs.max() + 1)
    ax.set_ylim(ys.min() - 1, ys.max() + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (east), m")
    ax.set_ylabel("y (north), m")
    ax.grid(alpha=0.3)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    dots, trails, rings, zlines = {}, {}, {}, {}
    for n, v in enumerate(vehicles):
        c = colors[n % len(colors)]
        (trails[v],) = ax.plot([], [], "-", color=c, lw=1.2, alpha=0.7)
        (dots[v],) = ax.plot([], [], "o", color=c, ms=8, label=f"vehicle {v}")
        (rings[v],) = ax.plot([], [], "o", mfc="none", mec=c, ms=14, alpha=0.6)
        (zlines[v],) = az.plot([], [], "-", color=c, lw=1.2)
    ax.legend(fontsize=8, loc="upper left")
    title = ax.set_title("")
    zs = np.concatenate([per[v]["z_up_m"] for v in vehicles])
    az.set_xlim(0, t_all[-1] if len(t_all) else 1)
    pad = max(0.01, 0.1 * (zs.max() - zs.min()))
    az.set_ylim(zs.min() - pad, zs.max() + pad)
    az.set_xlabel("t, s")
    az.set_ylabel("z (up), m")
    az.grid(alpha=0.3)
    fig.tight_layout()
    trail_n = int(trail_s * sc.control_rate_hz)

    def draw(k):
        t = t_all[k]
        for v in vehicles:
            d = per[v]
            kk = min(k, len(d["t_s"]) - 1)
            lo = max(0, kk - trail_n)
            trails[v].set_data(d["x_east_m"][lo : kk + 1], d["y_north_m"][lo : kk + 1])
            dots[v].set_data([d["x_east_m"][kk]], [d["y_north_m"][kk]])
            slot = sc.formation_model.desired(int(v), float(t))
            rings[v].set_data([slot[0]], [slot[1]])
            zlines[v].set_data(d["t_s"][: kk + 1], d["z_up_m"][: kk + 1])
        title.set_text(f"t = {t:5.2f} s   (rings: desired slots)")
        return []

    anim = animation.FuncAnimation(fig, draw, frames=frames, interval=1000.0 / fps)
    if fmt == "mp4":
        if not shutil.which("ffmpeg"):
            raise RuntimeError("mp4 needs ffmpeg on the PATH; use --format gif")
        path = run / "formation.mp4"
        anim.save(path, writer=animation.FFMpegWriter(fps=round(fps)))
    else:
        path = run / "formation.gif"
        anim.save(path, writer=animation.PillowWriter(fps=round(fps)))
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.animate", description="Animate a run folder.")
    p.add_argument("run", help="a run folder (with trajectory.csv)")
    p.add_argument("--fps", type=float, default=10.0)
    p.add_argument("--format", choices=("gif", "mp4"), default=None, help="default: mp4 where ffmpeg exists, else gif")
    a = p.parse_args(argv)
    fmt = a.format or ("mp4" if shutil.which("ffmpeg") else "gif")
    try:
        path = render(a.run, a.fps, fmt)
    except (FileNotFoundError, ValueError, RuntimeError, scenario_mod.ScenarioError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
