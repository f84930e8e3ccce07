"""One fleet's control periods in one process, with the SIL's hearing rules (pure code).

The analytical reference model and the benchmark's floor both fly a fleet without
sockets: each gives this loop the vehicles' states of a period and gets the steps'
results back, so what each vehicle hears is decided in one place, as the SIL's links
decide it:
- a follower hears the vehicle it follows (the scenario's topology: `Scenario.followed`)
  at the same period: in lockstep that sample is sent before the follower's period runs;
- any other vehicle it hears (a mesh: `Scenario.hears`) one period late: those samples
  cross in flight;
- a link that `[links] cut` takes out carries nothing while it is cut.
With sensors, what a vehicle sends is what it knows (its estimate), as in the SIL: every
vehicle's estimate of the period is made first, from that period's readings.
The plant (numpy rigid bodies, JSBSim) is the caller's.
"""

from __future__ import annotations

from typing import Sequence

from controllers.law import Heard, VehicleState
from controllers.scenario import Scenario
from controllers.sensors import Readings
from controllers.step import StepResult, VehicleStep


class FleetLoop:
    """The per-period hearing and stepping of a scenario's fleet (sc: a
    controllers.scenario.Scenario; steps: one VehicleStep per vehicle, 1..N in order)."""

    def __init__(self, sc: Scenario, steps: Sequence[VehicleStep]):
        n = sc.vehicles
        if len(steps) != n:
            raise ValueError(f"{len(steps)} steps for a fleet of {n}")
        self.sc, self.steps, self.period = sc, list(steps), 1.0 / sc.control_rate_hz
        # what each vehicle hears, decided once: (vehicle, followed?) pairs
        self.hearing = [[(j, j == sc.followed(i)) for j in sc.hears(i)] for i in range(1, n + 1)]
        self._cuts = bool(sc.links_cut)
        self._before: Sequence[VehicleState] | None = None  # the states of the period before

    def update(
        self, t: float, truths: Sequence[VehicleState], readings: Sequence[Readings | None] | None = None
    ) -> list[StepResult]:
        """Period t (s): every vehicle hears what the SIL would deliver by now, then decides;
        the results in vehicle order. `truths`: the vehicles' true states; `readings`: their
        sensors' readings of the period (None: no vehicle carries sensors). Raises
        cascade.LawFailure when a law fails."""
        sc, before, period, cuts = self.sc, self._before, self.period, self._cuts
        if readings is None:
            states = truths
        else:
            states = [step.know(t, truths[i], readings[i]) for i, step in enumerate(self.steps)]
        out = []
        for i, step in enumerate(self.steps):
            for j, followed in self.hearing[i]:
                if followed:
                    if not cuts or not sc.link_cut(j, i + 1, t):
                        step.hear(Heard(j, t, states[j - 1].r, states[j - 1].v))
                elif before is not None and (not cuts or not sc.link_cut(j, i + 1, t - period)):
                    step.hear(Heard(j, t - period, before[j - 1].r, before[j - 1].v))
            out.append(step.update(t, truths[i], None if readings is None else readings[i]))
        self._before = states
        return out
