"""Every example is an importable run(...) that flies; here with real assertions."""

import numpy as np
import pytest

from bridge import trajectory
from examples import repulsion_law

pytestmark = pytest.mark.flight


def _mean_distance_to_leader(path, vehicle, until_s=1.0):
    """Vehicle's mean horizontal distance from the leader over the first until_s (m)."""
    traj = trajectory.read(path)
    lead = (traj["vehicle"] == 1) & (traj["t_s"] <= until_s)
    other = (traj["vehicle"] == vehicle) & (traj["t_s"] <= until_s)
    d = np.hypot(traj["x_east_m"][lead] - traj["x_east_m"][other], traj["y_north_m"][lead] - traj["y_north_m"][other])
    return float(d.mean())


@pytest.mark.parametrize("sil", [True, False], ids=["sil", "reference"])
def test_the_repulsion_law_keeps_vehicle_2_off_the_leader_and_settles(sil, tmp_path):
    m = repulsion_law.run(tmp_path / "run", sil=sil)
    assert m["steady_error_m"] < 0.02 and m["settle_time_s"] < 5.0 and m["max_tilt_deg"] <= 30.0
    from analysis import reference
    from sil import launch

    if sil:
        base = launch.run(law="tracking", out=tmp_path / "tracking", plots=False, rrd=False)
        assert base.returncode == 0
    else:
        reference.run(tmp_path / "tracking", law="tracking")
    # Vehicle 2 starts 2 m behind the leader, inside the 2.5 m radius: pushed off while it joins.
    pushed = _mean_distance_to_leader(tmp_path / "run" / "trajectory.csv", 2)
    plain = _mean_distance_to_leader(tmp_path / "tracking" / "trajectory.csv", 2)
    assert pushed > plain + 0.02, (pushed, plain)


def _vehicle(m: dict, i: int) -> dict:
    return next(v for v in m["per_vehicle"] if v["vehicle"] == i)


@pytest.mark.parametrize("sil", [True, False], ids=["sil", "reference"])
def test_the_consensus_mesh_holds_the_follower_whose_leader_link_is_cut(sil, tmp_path):
    from examples import consensus_law

    m = consensus_law.run(tmp_path / "run", sil=sil)
    assert m["max_tilt_deg"] <= 30.0 and m["steady_error_m"] < 0.05
    assert _vehicle(m, 4)["steady_slot_error_m"] < 0.05  # in its slot, from vehicles 2 and 3 alone
    if sil:  # the cut is real: the leader's samples to vehicle 4 all went, and only those
        links = {ln["link"]: ln for ln in m["links"]}
        cut = links["leader->vehicle4"]
        assert cut["delivered"] == 0 and cut["injected_loss"] == cut["sent"] > 1000
        assert links["leader->vehicle2"]["delivered"] == links["leader->vehicle2"]["sent"]
        assert links["vehicle2->vehicle4"]["delivered"] > 1000
    # Under tracking the same vehicle builds its reference on the leader it never hears, and
    # holds where it stands: the law, not the links, is what keeps it in formation.
    plain = consensus_law.run(tmp_path / "tracking", sil=False, law="tracking")
    assert _vehicle(plain, 4)["steady_slot_error_m"] > 5.0
    assert _vehicle(plain, 2)["steady_slot_error_m"] < 0.05
