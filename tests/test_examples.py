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
    from bridge import launch

    if sil:
        base = launch.run(law="tracking", out=tmp_path / "tracking", plots=False)
        assert base.returncode == 0
    else:
        reference.run(tmp_path / "tracking", law="tracking")
    # Vehicle 2 starts 2 m behind the leader, inside the 2.5 m radius: pushed off while it joins.
    pushed = _mean_distance_to_leader(tmp_path / "run" / "trajectory.csv", 2)
    plain = _mean_distance_to_leader(tmp_path / "tracking" / "trajectory.csv", 2)
    assert pushed > plain + 0.02, (pushed, plain)
