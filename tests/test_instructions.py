"""Instruction counts of the floor and of a lockstep pack (analysis/instructions.py): the
arithmetic, the errors, and, with valgrind installed, that a count holds from run to run
and tells the pack's work from the floor's (counts, not clocks)."""

import pytest

from analysis import bench, instructions

pytestmark = pytest.mark.flight

needs_valgrind = pytest.mark.skipif(not instructions.available(), reason="valgrind is not installed here")


def test_a_vehicle_period_is_the_difference_of_two_flights_over_the_periods_between_them():
    # 3 vehicles, 90 Hz, 2 s and 20 s: 4,860 vehicle-periods between them
    assert instructions.per_vehicle_period((1_000_000, 1_000_000 + 4860 * 500), 3, 2.0, 20.0, 90.0) == 500.0


def test_the_count_is_read_from_valgrinds_summary_or_the_error_says_what_ran():
    assert instructions._refs("==1== \n==1== I   refs:      1,840,053,294\n", "x") == 1_840_053_294
    with pytest.raises(instructions.InstructionCountError, match="the floor of 3 vehicles: no instruction count"):
        instructions._refs("Traceback: boom", "the floor of 3 vehicles")


def test_without_valgrind_the_counts_say_so(monkeypatch):
    monkeypatch.setattr(instructions, "available", lambda: False)
    with pytest.raises(instructions.InstructionCountError, match="valgrind is not on the PATH"):
        instructions.measure()
    with pytest.raises(bench.AgainstError, match="valgrind is not on the PATH"):
        bench.against_counted("HEAD", log=lambda m: None)
    assert bench.main(["--instructions", "--runs", "1"]) == 2


@needs_valgrind
def test_the_same_code_counts_the_same_and_a_pack_does_more_than_the_floor():
    r = instructions.measure(n=1, short_s=0.2, long_s=1.0)
    assert r["floor_per_vehicle_period"] > 0
    # the pack does the floor's work and the SIL's: X-Plane datagrams, rows, tlog, telemetry
    assert r["pack_per_vehicle_period"] > r["floor_per_vehicle_period"]
    assert r["pack_over_floor"] == pytest.approx(r["pack_per_vehicle_period"] / r["floor_per_vehicle_period"], 1e-2)
    assert "pack / floor" in bench.instructions_line(r)
    same = bench.against_counted("HEAD", n=1, short_s=0.2, long_s=1.0, log=lambda m: None)
    assert same["floor_ratio"] == pytest.approx(1.0, abs=0.02)  # HEAD against itself: the same count
    assert "instructions a vehicle-period" in bench.against_counted_table(same)
