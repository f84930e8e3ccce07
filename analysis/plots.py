"""The paper's figures from a trajectory.csv: Fig. 6 (time response), Fig. 7 (x-y), I_a."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bridge import trajectory  # noqa: E402

AXES = (("x_east_m", "xd_east_m", "x (east), m"), ("y_north_m", "yd_north_m", "y (north), m"),
        ("z_up_m", "zd_up_m", "z (up), m"))


def time_response(traj: dict, path: Path, reference: dict | None = None, title: str = "") -> None:
    """Fig. 6: commands solid red, SIL dashed black, reference (if given) dashed blue."""
    vehicles = np.unique(traj["vehicle"]).astype(int)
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


def xy(traj: dict, path: Path, slots: dict | None = None) -> None:
    """Fig. 7: each vehicle's path on the x-y plane."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for v in np.unique(traj["vehicle"]).astype(int):
        sel = traj["vehicle"] == v
        ax.plot(traj["x_east_m"][sel], traj["y_north_m"][sel], lw=1.5, label=f"vehicle {v}")
        ax.plot(traj["x_east_m"][sel][-1], traj["y_north_m"][sel][-1], "o", color=ax.lines[-1].get_color())
    ax.set_xlabel("x (east), m")
    ax.set_ylabel("y (north), m")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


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


def run_folder(run: Path, traj: dict | None = None, band_m: float | None = None) -> None:
    traj = traj if traj is not None else trajectory.read(run / "trajectory.csv")
    time_response(traj, run / "time_response.png")
    xy(traj, run / "xy.png")
    formation_error({"$I_a$": trajectory.formation_error(traj)}, run / "formation_error.png", band_m)
