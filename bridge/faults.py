"""A seeded fault layer for the links (the kernel's netem is not available here).

Faults are decided on the receiving side, per datagram, from (seed, link, frame) alone:
the same scenario and seed lose, delay, duplicate and reorder the same datagrams however
fast the machine runs, so a faulty lockstep flight is still reproducible.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from dataclasses import dataclass


@dataclass(frozen=True)
class LinkFaultSpec:
    loss: float = 0.0  # probability that a datagram is lost
    delay_ms: float = 0.0  # added latency, ms
    duplicate: float = 0.0  # probability that a datagram arrives twice
    reorder: float = 0.0  # probability that a datagram is held 1-3 control periods more (overtaken)
    outages_s: tuple[tuple[float, float], ...] = ()  # windows of simulated time when nothing gets through

    def __post_init__(self):
        for name in ("loss", "duplicate", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {v}")
        if self.delay_ms < 0:
            raise ValueError(f"delay_ms must be >= 0, got {self.delay_ms}")
        for a, b in self.outages_s:
            if not 0 <= a < b:
                raise ValueError(f"outages_s: a window is [start, end] in s with 0 <= start < end, got [{a}, {b}]")

    @property
    def active(self) -> bool:
        return bool(self.loss or self.delay_ms or self.duplicate or self.reorder or self.outages_s)


NO_FAULTS = LinkFaultSpec()


class LinkFaults:
    """Decides the fate of each datagram on one link: the delays after which it arrives."""

    def __init__(self, spec: LinkFaultSpec, seed: int, link_id: int, period_s: float):
        self.spec, self.seed, self.link_id, self.period = spec, seed, link_id, period_s
        self.lost = 0
        self.duplicated = 0
        self._copies: Counter = Counter()

    def fate(self, frame: int, t_sent: float) -> tuple[float, ...]:
        """Delays (s) after which the datagram of `frame`, sent at simulated time t_sent,
        is delivered: () if it is lost, two values if it is duplicated."""
        spec = self.spec
        if not spec.active:
            return (0.0,)
        if any(a <= t_sent < b for a, b in spec.outages_s):
            self.lost += 1
            return ()
        rng = random.Random(f"{self.seed}:{self.link_id}:{frame}")  # str seeds are stable across runs
        if rng.random() < spec.loss:
            self.lost += 1
            return ()
        d = spec.delay_ms / 1000.0
        if rng.random() < spec.reorder:
            d += self.period * rng.randint(1, 3)
        if rng.random() < spec.duplicate:
            self.duplicated += 1
            return (d, d + self.period * rng.random())
        return (d,)

    def fate_of_copy(self, frame: int, t_sent: float) -> tuple[float, ...]:
        """fate() for links where a frame is sent again until it gets through (the lockstep
        X-Plane link): each copy of a frame gets its own draw, so a retry can succeed."""
        self._copies[frame] += 1
        return self.fate(frame * 1000 + self._copies[frame], t_sent)

    def delivery_frame(self, frame: int, delay_s: float) -> int:
        """Lockstep: the first control frame at which a datagram of `frame` delayed by delay_s is there."""
        return frame + math.ceil(delay_s / self.period - 1e-9)
