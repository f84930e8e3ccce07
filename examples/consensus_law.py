"""A consensus law on the formation's offsets, written only against the documented
interface (controllers/law.py): each follower agrees with the vehicles it hears on where
the formation is, rather than tracking the leader alone.

    python -m bridge.launch --law examples.consensus_law:OffsetConsensus --scenario examples/consensus_mesh.toml

The leader tracks its reference (the path). Follower i, hearing vehicles j, asks for

    a = a*_i - kp (r_i - mean_j [r_j + s_i - s_j]) - kd (v_i - mean_j [v_j + u_i - u_j])

where r_j, v_j is vehicle j's newest sample carried forward to now by its velocity, and
s, u the slots' positions and velocities (LawInput.slots: s_i - s_j is the offset the
formation keeps from j to i, turned with the path's heading in the leader's frame;
a*_i the slot's acceleration). This is the consensus with offsets of Ren and Beard
(Distributed Consensus in Multi-vehicle Cooperative Control, 2008, ch. 7) for double
integrators, with the leader a member every follower's agreement reaches through the
graph. In a mesh a follower that cannot hear the leader is held in its slot by the
followers that can. Before it hears anyone it tracks its own reference (`inp.ref`).
"""

from __future__ import annotations

from pathlib import Path

from controllers.law import Acceleration, LawParamError, PositionLaw

SPEC = "examples.consensus_law:OffsetConsensus"
SCENARIO = Path(__file__).with_name("consensus_mesh.toml")


class OffsetConsensus(PositionLaw):
    defaults = {
        "kp": 6.29,  # 1/s^2, gain on the disagreement in position (the paper's wn^2)
        "kd": 3.91,  # 1/s, gain on the disagreement in velocity (2 zeta wn)
    }

    def __init__(self, params=None, airframe=None):
        super().__init__(params, airframe)
        for key in ("kp", "kd"):
            if not self.params[key] > 0:
                raise LawParamError(key, f"must be > 0, got {self.params[key]!r}")

    def update(self, inp):
        r, v = inp.state.r, inp.state.v
        kp, kd = self.params["kp"], self.params["kd"]
        if inp.vehicle == 1 or not inp.heard:
            target_r, target_v, a_ff = inp.ref.r, inp.ref.v, inp.ref.a
        else:
            me = inp.slots[inp.vehicle]
            tr, tv = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
            for h in inp.heard:
                age = inp.t - h.t_s
                other = inp.slots[h.vehicle]
                for k in range(3):
                    tr[k] += h.r[k] + h.v[k] * age + me.r[k] - other.r[k]
                    tv[k] += h.v[k] + me.v[k] - other.v[k]
            n = len(inp.heard)
            target_r, target_v, a_ff = [x / n for x in tr], [x / n for x in tv], me.a
        return Acceleration(tuple(a_ff[k] - kp * (r[k] - target_r[k]) - kd * (v[k] - target_v[k]) for k in range(3)))


def run(out: str | Path, sil: bool = True, duration_s: float = 20.0, law: str = SPEC) -> dict:
    """Fly examples/consensus_mesh.toml (a mesh of 4, the leader's link to vehicle 4 cut)
    with this law (or another, to compare) through the SIL (sil=True: processes, UDP,
    MAVLink) or the analytical reference model. Returns the metrics.

    The fleet's nodes import this module by name, so the folder holding `examples/` (the
    repository) must be the working directory or on PYTHONPATH."""
    if sil:
        from sil import launch

        res = launch.run(scenario=SCENARIO, law=law, duration_s=duration_s, out=Path(out), plots=False)
        if res.returncode:
            raise RuntimeError(f"the flight failed: {res.error}")
        return res.metrics
    from analysis import reference

    return reference.run(out, scenario=SCENARIO, law=law, vehicles=None, duration_s=duration_s)


if __name__ == "__main__":
    import sys

    m = run(sys.argv[1] if len(sys.argv) > 1 else "runs/example-consensus")
    print(f"steady error {m['steady_error_m']:.4f} m, settle time {m['settle_time_s']} s")
