"""A follower's view of its leader (pure: samples and times in, decisions out).

It keeps the newest leader sample (an older one is ignored and counted) and runs the
leader-loss failsafe: when the newest sample is older than `timeout_s` of simulated time,
the leader is lost and the follower holds its last formation slot; when fresh data comes
back it rejoins. A timeout of None or 0 disables the failsafe (no action is taken).
"""

from __future__ import annotations

from typing import Any

from controllers.law import Heard


class LeaderTracker:
    def __init__(self, timeout_s: float | None = 0.5):
        self.timeout = timeout_s if timeout_s else None
        self.latest: Heard | None = None
        self.lost = False
        self.rejected_old = 0
        self.events: list[dict[str, Any]] = []

    def offer(self, sample: Heard) -> bool:
        """Accept a sample (anything with t_s, r and v) if it is newer than the newest accepted one."""
        if self.latest is not None and sample.t_s <= self.latest.t_s:
            self.rejected_old += 1
            return False
        self.latest = sample
        return True

    def age(self, t: float) -> float:
        """Seconds since the newest sample was taken (since t = 0 if none came yet)."""
        return t - (self.latest.t_s if self.latest is not None else 0.0)

    def update(self, t: float) -> str | None:
        """Call once per control period at simulated time t: 'leader_lost' or 'leader_regained'
        on a change, else None."""
        if self.timeout is None:
            return None
        latest = self.latest
        stale = t - (latest.t_s if latest is not None else 0.0) > self.timeout + 1e-9  # age(t) > timeout
        event = None
        if stale and not self.lost:
            self.lost, event = True, "leader_lost"
        elif not stale and self.lost:
            self.lost, event = False, "leader_regained"
        if event:
            self.events.append({"t_s": round(t, 6), "event": event, "age_s": round(self.age(t), 6)})
        return event
