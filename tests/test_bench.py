"""The benchmark tool runs and reports every figure (what it measures is not asserted: no
timing in tests)."""

import pytest

from analysis import bench
from bridge import lanes

pytestmark = pytest.mark.flight


def test_bench_reports_every_figure():
    r = bench.run(
        runs=1,
        sizes=(1,),
        rt_sizes=(1,),
        rt_duration_s=1.0,
        log=lambda m: None,
        sweep_flights=2,
        scale_sizes=(2,),
        startup_sizes=(2,),
        lockstep_big=2,
    )
    for key in (
        "rtf_3",
        "loop_s_3",
        "command_s_3",
        "floor_rtf_3",
        "sil_over_floor",
        "sil_over_floor_of_medians",
        "rtf_by_n",
        "realtime_by_n",
        "period_breakdown_3",
        "machine",
        "rtf_3_without_rrd",
        "rrd_rtf_ratio",
        "call_s_3_without_rrd",
        "rtf_3_pairs",
    ):
        assert r[key] is not None, key
    assert set(r["rtf_by_n"]) == set(r["cpu_us_by_n"]) == {"1"} and set(r["realtime_by_n"]) == {"1"}
    assert r["cpu_us_by_n"]["1"]["controller"] > 0 and r["cpu_us_by_n"]["1"]["sim"] > 0
    assert set(r["without_lanes"]) == {"1"} and r["without_lanes"]["1"]["rtf"] > 0
    rt = r["realtime_by_n"]["1"]
    assert rt["p50_ms"] > 0 and 0.0 <= rt["missed_share"] <= 1.0
    nodes = r["period_breakdown_3"]["per_vehicle_in_flight"]
    assert {"fdm", "decode", "encode", "send", "wait"} <= set(nodes["sim_us"])
    assert {"control", "log", "sim_wait", "sim_decode", "lane_wait"} <= set(nodes["controller_us"])
    alone = r["period_breakdown_3"]["alone_us"]
    assert alone["fdm_step_4x360Hz"] > 0
    assert alone["fdm_step_4x360Hz_after_1ms_idle"] > 0 and alone["fdm_step_4x360Hz_after_11.1ms_idle"] > 0
    flood = r["realtime_flood_3"]
    assert flood["p50_ms"] > 0 and 0.0 <= flood["missed_share"] <= 1.0
    assert isinstance(flood["commands_sent"], int) and isinstance(flood["commands_handled"], int)
    assert (
        r["sweep_flights_per_s"] > 0
        and r["sweep_cpu_per_flight_s"] > 0
        and set(r["sweep_by_workers"]) == {"1", "2", "1x1cpu"}
    )
    assert r["sweep_speedup_2_over_1"] > 0 and r["sweep_speedup_2_over_1_same_cpus"] > 0
    floor_s = 20.0 / r["host_speed"]["sweeps"]  # the paper triangle's 20 s, at the floor's speed
    assert r["sweep_cpu_per_flight_over_floor"] == pytest.approx(r["sweep_cpu_per_flight_s"] / floor_s)
    up = r["startup_by_n"]["2"]
    assert up["warm_s"] > 0 and up["cold_s"] > 0
    assert r["lockstep_big"]["vehicles"] == 2 and r["lockstep_big"]["rtf"] > 0
    assert r["lockstep_big_command"]["vehicles"] == 2 and r["lockstep_big_command"]["wall_s"] > 0
    big = r["realtime_at_scale"]["2"]
    assert 0.0 <= big["missed_pct"] <= 100.0 and big["crashes"] >= 0 and big["leader_samples_lost"] >= 0
    assert big["leader_samples_unread_at_end"] >= 0 and big["cpu_us_per_vehicle_period"] > 0
    packed = r["realtime_at_scale_packed"]["2"]
    assert packed["pack"] == 2 and 0.0 <= packed["missed_pct"] <= 100.0 and packed["cpu_us_per_vehicle_period"] > 0
    per_cpu = -(-2 // len(lanes.usable_cpus()))  # the large lockstep fleet: a pack per CPU
    assert r["lockstep_big_packed"]["pack"] == per_cpu and r["lockstep_big_packed"]["rtf"] > 0
    assert list(r["host_speed"]) == ["start", "fleets_at_scale", "sweeps", "end"]
    assert r["host_speed"]["start"] == r["floor_rtf_3"] and all(v > 0 for v in r["host_speed"].values())
    text = bench.table(r)
    assert "this host's speed through the run (floor_rtf_3 at start / fleets at scale / sweeps / end)" in text
    assert "rtf_3" in text and "floor" in text and "without lanes" in text and "commands at the leader" in text
    assert "start-up, 2 vehicles" in text and "lockstep, 2 vehicles, warm-started" in text
    assert "the whole command for 2 vehicles, 1 s (`python -m bridge.launch --vehicles 2 --duration 1`" in text
    assert "the whole command as typed" in text
    assert "sweep, 2 workers: CPU a flight / the floor's time for the same flight" in text
    assert "realtime 90 Hz, 2 vehicles, as process pairs (`--pack 0`): missed" in text
    assert "lockstep, 2 vehicles, warm-started, as process pairs (`--pack 0`)" in text
    assert "realtime 90 Hz, 2 vehicles, in packs of 2 (`--pack 2`): missed" in text
    assert f"lockstep, 2 vehicles, warm-started, in packs of {per_cpu}" in text


def test_against_flies_the_floor_of_a_revision_beside_the_working_tree(capsys):
    before = bench.subprocess.run(["git", "-C", str(bench.ROOT), "worktree", "list"], capture_output=True, text=True)
    r = bench.against("HEAD", rounds=2, n=1, duration_s=1.0, log=lambda m: None)
    assert len(r["floor_rtf_against"]) == len(r["floor_rtf_working_tree"]) == 2
    assert all(x > 0 for x in r["floor_rtf_against"] + r["floor_rtf_working_tree"])
    assert r["floor_ratio"] == pytest.approx(r["floor_rtf_working_tree_median"] / r["floor_rtf_against_median"])
    assert "floor ratio, working tree / HEAD" in bench.against_table(r)
    after = bench.subprocess.run(["git", "-C", str(bench.ROOT), "worktree", "list"], capture_output=True, text=True)
    assert after.stdout == before.stdout  # its worktree is gone


def test_against_names_a_revision_it_cannot_check_out():
    with pytest.raises(bench.AgainstError, match="no-such-revision"):
        bench.against("no-such-revision", rounds=1, n=1, duration_s=1.0, log=lambda m: None)


def test_realtime_capacity_is_found_by_bisection():
    flown = []

    def fly(n):  # a host that holds 37 vehicles and no more
        flown.append(n)
        return {"ok": n <= 37, "crashes": 0, "cpu_us_per_vehicle_period": 100.0}

    host = bench.steadiness_of([0.001] * 8 + [0.002] * 2, [[0.001] * 10, [0.0011] * 10])
    c = bench.realtime_capacity(lo=3, hi=128, fly=fly, log=lambda m: None, steadiness=lambda: host)
    assert c["realtime_capacity"] == 37
    assert len(flown) <= 2 + 7 and set(c["probes"]) == {str(n) for n in flown}
    line = bench.capacity_line(c)
    assert "37 vehicles" in line
    # 100 us a vehicle-period at 90 Hz fills 2 CPUs at 222 vehicles; half that where the host runs at half speed
    m = c["model"]
    cpus = m["cpus"]
    assert m["cpu_bound_vehicles"] == pytest.approx(cpus * 1e6 / (100.0 * 90.0))
    assert m["slow_stretch_bound_vehicles"] == pytest.approx(m["cpu_bound_vehicles"] / 2.0)
    assert m["cpu_share_at_capacity"] == pytest.approx(37 / m["cpu_bound_vehicles"])
    assert f"at {m['slow_stretch_bound_vehicles']:.0f} in the host's slower stretches" in line and "2.00x" in line

    def no_host():
        raise OSError("no fork")

    quiet = bench.realtime_capacity(lo=3, hi=128, fly=lambda n: {"ok": False}, log=lambda m: None, steadiness=no_host)
    assert quiet["realtime_capacity"] == 0 and quiet["model"]["host"] is None
    crashed = bench.realtime_capacity(
        lo=3, hi=8, fly=lambda n: {"ok": True, "crashes": n > 5}, log=lambda m: None, steadiness=lambda: host
    )
    assert crashed["realtime_capacity"] == 5


def test_steadiness_of_a_host_reads_its_slow_stretches():
    # a CPU that runs at half speed a fifth of the time, and 1.25x slower while the other works
    alone = [0.002] * 80 + [0.004] * 20
    s = bench.steadiness_of(alone, [[0.0025] * 50, [0.0025] * 50])
    assert s["slow_ratio"] == pytest.approx(2.0) and s["busy_ratio"] == pytest.approx(1.25)
    assert s["work_ms_p50"] == pytest.approx(2.0) and s["work_ms_p90"] == pytest.approx(4.0)
    steady = bench.steadiness_of([0.002] * 10, [[0.002] * 10])
    assert steady["slow_ratio"] == 1.0 == steady["busy_ratio"]
    with pytest.raises(ValueError, match="alone and with every CPU busy"):
        bench.steadiness_of([], [[0.002]])
