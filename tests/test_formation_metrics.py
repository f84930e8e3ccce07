"""Leader-follower slots, the reference trajectory, and the figures of merit."""

import numpy as np
import pytest

from analysis import metrics
from controllers import formation
from controllers.formation import FormationSpec

PAPER = FormationSpec()


def test_paper_triangle_slots():
    assert formation.slot(1, PAPER) == (0.0, 0.0, 0.0)
    assert formation.slot(2, PAPER) == (-2.6, -1.5, 0.0)
    assert formation.slot(3, PAPER) == (-2.6, 1.5, 0.0)


def test_v_extends_row_by_row():
    assert formation.slot(4, PAPER) == pytest.approx((-5.2, -3.0, 0.0))
    assert formation.slot(5, PAPER) == pytest.approx((-5.2, 3.0, 0.0))
    assert formation.slot(6, PAPER) == pytest.approx((-7.8, -4.5, 0.0))


def test_leader_reference_is_eq31():
    r, v = formation.leader_reference(4.0, PAPER)
    assert r == (2.0, 0.0, 2.0) and v == (0.5, 0.0, 0.0)


def test_follower_command_is_leader_plus_slot():
    r, v = formation.command(3, 1.0, PAPER, (1.0, 0.2, 2.1), (0.4, 0.0, 0.1))
    assert r == pytest.approx((-1.6, 1.7, 2.1)) and v == (0.4, 0.0, 0.1)
    with pytest.raises(ValueError, match="leader"):
        formation.command(2, 1.0, PAPER)


def test_settle_time_and_steady_error():
    t = np.arange(0, 10.0, 0.5)
    ia = np.where(t < 3.0, 1.0, 0.01)
    assert metrics.settle_time(t, ia, 0.05) == 3.0
    assert metrics.steady_error(t, ia, 5.0) == 0.01
    assert metrics.settle_time(t, np.ones_like(t), 0.05) == float("inf")
