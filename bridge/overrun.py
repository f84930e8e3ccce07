"""Watching a realtime fleet's timing while it flies, from the sim nodes' tick reports. Pure code.

Each realtime sim node reports every REPORT_EVERY ticks (half a second at 90 Hz) its ticks so
far, how many of them missed their slot (started a whole period late) and the worst lateness
of the window (ms). From these the launcher knows, while the vehicles fly:

- `behind`: the fleet is past the limits a whole flight is judged by (sil/runfolder.py:
  0.1 % of ticks missed, or 5 ms of lateness): the progress line says so;
- `sustained`: one sim node missed more than SUSTAINED_MISSED_PCT of its ticks in each of
  SUSTAINED_WINDOWS reports in a row (one second): the flight no longer shows what the laws
  would do, and `--on-overrun stop` ends it there.
"""

from __future__ import annotations

from dataclasses import dataclass

REPORT_EVERY = 45  # ticks between a sim node's reports (0.5 s at 90 Hz)
SUSTAINED_MISSED_PCT = 10.0  # % of a window's ticks missed ...
SUSTAINED_WINDOWS = 2  # ... in this many windows in a row, on one node


@dataclass
class _Node:
    ticks: int = 0
    missed: int = 0
    late_ms: float = 0.0  # the last window's worst lateness
    run: int = 0  # windows in a row past SUSTAINED_MISSED_PCT


class OverrunWatch:
    """The fleet's timing so far: `report()` each sim node's tick report as it comes."""

    def __init__(self, vehicles: int, control_rate_hz: float, missed_pct_max: float, late_ms_max: float):
        self.vehicles, self.rate = vehicles, control_rate_hz
        self.missed_pct_max, self.late_ms_max = missed_pct_max, late_ms_max
        self._nodes: dict[int, _Node] = {}
        self.first_sustained: dict | None = None  # {t_s, vehicle, window_missed_pct}: when it began

    def report(self, vehicle: int, ticks: int, missed: int, late_ms: float) -> None:
        """Vehicle's sim node: `ticks` flown and `missed` of them so far (cumulative), and the
        worst lateness (ms) of the ticks since its last report."""
        node = self._nodes.setdefault(vehicle, _Node())
        window = ticks - node.ticks
        if window <= 0:
            return  # a repeated or stale report
        share = 100.0 * (missed - node.missed) / window
        node.ticks, node.missed, node.late_ms = ticks, missed, late_ms
        node.run = node.run + 1 if share > SUSTAINED_MISSED_PCT else 0
        if node.run >= SUSTAINED_WINDOWS and self.first_sustained is None:
            self.first_sustained = {
                "t_s": round(ticks / self.rate, 6),
                "vehicle": vehicle,
                "window_missed_pct": round(share, 3),
            }

    @property
    def missed_pct(self) -> float:
        ticks = sum(n.ticks for n in self._nodes.values())
        return 100.0 * sum(n.missed for n in self._nodes.values()) / ticks if ticks else 0.0

    @property
    def late_ms(self) -> float:
        """The worst lateness of the nodes' latest windows (ms)."""
        return max((n.late_ms for n in self._nodes.values()), default=0.0)

    @property
    def behind(self) -> bool:
        return self.missed_pct >= self.missed_pct_max or self.late_ms >= self.late_ms_max

    @property
    def sustained(self) -> bool:
        return self.first_sustained is not None

    def text(self) -> str:
        """What the launcher says while the fleet is behind."""
        return (
            f"this host is not holding {self.rate:g} Hz for {self.vehicles} vehicles: "
            f"{self.missed_pct:.2f} % of ticks missed, up to {self.late_ms:.0f} ms late"
        )

    def stop_text(self) -> str:
        """Why `--on-overrun stop` ended the flight."""
        f = self.first_sustained
        if f is None:
            return "the fleet kept up with the wall clock"
        return (
            f"stopped at t = {f['t_s']:.2f} s (--on-overrun stop): this host cannot hold {self.rate:g} Hz for "
            f"{self.vehicles} vehicles: vehicle {f['vehicle']}'s sim missed {f['window_missed_pct']:.0f} % of its "
            f"ticks for {SUSTAINED_WINDOWS * REPORT_EVERY / self.rate:.1f} s; try packs (--pack K), lockstep "
            "(no --realtime), or fewer vehicles"
        )
