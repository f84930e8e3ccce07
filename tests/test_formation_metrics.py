"""Leader-follower slots, the reference trajectory, and the figures of merit."""

import numpy as np
import pytest

from controllers import paths
from controllers.formation import Formation, FormationSpec
from sil import metrics
from tests.conftest import summary_of

PAPER = Formation(paths.Line((0.0, 0.0, 2.0)), FormationSpec(), 6)


def test_paper_triangle_slots():
    assert PAPER.slots[:3] == ((0.0, 0.0, 0.0), (-2.6, -1.5, 0.0), (-2.6, 1.5, 0.0))


def test_v_extends_row_by_row():
    assert PAPER.slots[3] == pytest.approx((-5.2, -3.0, 0.0))
    assert PAPER.slots[4] == pytest.approx((-5.2, 3.0, 0.0))
    assert PAPER.slots[5] == pytest.approx((-7.8, -4.5, 0.0))


def test_leader_reference_is_eq31():
    ref = PAPER.reference(1, 4.0)
    assert ref.r == (2.0, 0.0, 2.0) and ref.v == (0.5, 0.0, 0.0)
    assert PAPER.desired(2, 4.0) == (2.0 - 2.6, -1.5, 2.0)


def test_follower_command_is_leader_plus_slot():
    ref = PAPER.reference(3, 1.0, 1, (1.0, 0.2, 2.1), (0.4, 0.0, 0.1))
    assert ref.r == pytest.approx((-1.6, 1.7, 2.1)) and ref.v == (0.4, 0.0, 0.1)
    with pytest.raises(ValueError, match="vehicle 1"):
        PAPER.reference(2, 1.0)


def test_settle_time_and_steady_error():
    t = np.arange(0, 10.0, 0.5)
    ia = np.where(t < 3.0, 1.0, 0.01)
    assert metrics.settle_time(t, ia, 0.05) == 3.0
    assert metrics.steady_error(t, ia, 5.0) == 0.01
    assert metrics.settle_time(t, np.ones_like(t), 0.05) == float("inf")


def test_the_summary_says_when_the_steady_window_starts_before_the_formation_settled():
    m = {"flown_s": 6.0, "duration_s": 6.0, "settle_time_s": 2.54, "steady_error_m": 1.0063, "steady_window_s": 5.0}
    assert "starts before the formation settled: fly longer than 7.5 s" in summary_of(m)
    m.update(flown_s=20.0, duration_s=20.0, steady_error_m=0.0057)
    assert "starts before" not in summary_of(m)
    m.update(settle_time_s=None)  # never settled: the settle time says so already
    assert "starts before" not in summary_of(m)
