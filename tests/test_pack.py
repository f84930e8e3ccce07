"""Packs (--pack K): several vehicles in one process, each still behind its own sockets.

Lockstep packs must fly the same flight to the last bit as the paper's process pairs; a
realtime pack reports each vehicle's ticks; a MAVLink client steers a packed vehicle on its
own port. No clock is judged here (how fast packs are is the benchmark's).
"""

import dataclasses
import json
import math
import subprocess
import sys

import pytest
from pymavlink import mavutil

from bridge import stamps
from sil import fleet_start, launch, runfolder
from sil import scenario as scenario_mod
from tests.conftest import free_udp_port, summary_of, until_message

M = mavutil.mavlink
CHAIN = scenario_mod.SCENARIO_DIR / "chain_six.toml"


def test_vehicles_go_into_packs_in_order():
    assert fleet_start.pack_groups(7, 3) == [[1, 2, 3], [4, 5, 6], [7]]
    assert fleet_start.pack_groups(3, 10) == [[1, 2, 3]]
    with pytest.raises(ValueError, match="at least one vehicle"):
        fleet_start.pack_groups(3, 0)


def test_large_realtime_fleets_and_every_lockstep_fleet_fly_in_packs_unless_told_otherwise(monkeypatch):
    assert launch.default_pack(3, realtime=True, fleet_file=False) == 0  # the paper's process pairs
    assert launch.default_pack(launch.AUTO_PACK_ABOVE, realtime=True, fleet_file=False) == 0
    assert launch.default_pack(60, realtime=True, fleet_file=False) == launch.AUTO_PACK
    assert launch.default_pack(60, realtime=True, fleet_file=True) == 0  # other hosts: a pair each
    # lockstep: a pack per usable CPU, the last one smaller; a mesh and other hosts: pairs
    monkeypatch.setattr(launch.lanes, "usable_cpus", lambda: [0, 1])
    assert [launch.default_pack(n, realtime=False, fleet_file=False) for n in (1, 2, 3, 100)] == [1, 1, 2, 50]
    assert launch.default_pack(3, realtime=False, fleet_file=False, mesh=True) == 0
    assert launch.default_pack(3, realtime=False, fleet_file=True) == 0
    assert launch.default_pack(3, realtime=False, fleet_file=False, use_lanes=False) == 0  # --no-lanes: pairs


@pytest.mark.flight
def test_the_command_line_packs_a_large_realtime_fleet_and_says_so(tmp_path):
    n = launch.AUTO_PACK_ABOVE + 1
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--vehicles",
            str(n),
            "--realtime",
            "--duration",
            "0.5",
            "--gcs",
            "none",
            "--api-port-base",
            "0",
            "--no-plots",
            "--no-rrd",
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert f"note: {n} vehicles in realtime fly in packs of {launch.AUTO_PACK}" in r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["pack"] == launch.AUTO_PACK and m["realtime"]["ticks"] == n * 45
    assert len(list((tmp_path / "run").glob("pack*.log"))) == -(-n // launch.AUTO_PACK)


def test_the_summary_says_a_fleet_flew_in_packs_and_what_else_to_try():
    sim = {"ticks": 900, "missed_deadlines": 20, "tick_lateness_ms": {"p50": 0.1, "p99": 44.0, "max": 300.0}}
    m = {
        "flown_s": 10.0,
        "duration_s": 10.0,
        "settle_time_s": None,
        "realtime_factor": 0.9,
        "vehicles": 100,
        "mode": "realtime",
        "steady_error_m": 1.0,
        "realtime": runfolder.realtime_health([sim]),
        "pack": 10,
    }
    text = summary_of(m)
    assert "100 vehicles, law tracking, realtime in packs of 10, flew 10.00" in text
    assert "WARNING: this host could not hold 90 Hz for 100 vehicles" in text and "Try lockstep" in text
    assert "--pack K" not in text  # it is packed already
    m["pack"] = 0
    text = summary_of(m)
    assert "realtime, flew" in text and "Try packs (--pack K" in text


def test_the_summary_of_a_large_fleet_lists_the_leader_and_the_followers_furthest_from_their_slots():
    per = [
        {
            "vehicle": i,
            "final_slot_error_m": 0.001 * (i % 17),
            "max_tilt_deg": 5.0,
            "thrust_min_n": 20.0,
            "thrust_max_n": 24.0,
        }
        for i in range(1, 101)
    ]

    def table(text):
        lines = text.splitlines()
        start = lines.index("  vehicle  final slot error  max tilt  thrust range") + 1
        return [int(line.split()[0]) for line in lines[start:] if line.split()[0].isdigit()]

    text = summary_of({"vehicles": 100, "per_vehicle": per})
    # i % 17 is 16 for 16, 33, 50, 67, 84 and 15 for 15, 32, 49, 66, 83, 100: the eleven largest
    assert table(text) == [1, 15, 16, 32, 33, 49, 50, 66, 67, 83, 84, 100]
    assert "the leader and the 11 of 99 followers furthest from their slots" in text
    text = summary_of({"per_vehicle": per[:3]})
    assert table(text) == [1, 2, 3] and "followers furthest" not in text


def test_bad_packs_are_refused_before_anything_starts(tmp_path):
    with pytest.raises(scenario_mod.ScenarioError, match="--pack must be"):
        launch.run(pack=-1, out=tmp_path / "a", plots=False, rrd=False)
    mesh = tmp_path / "mesh.toml"
    mesh.write_text('name = "mesh"\nvehicles = 3\nduration_s = 1.0\n[topology]\nkind = "mesh"\n')
    with pytest.raises(scenario_mod.ScenarioError, match="a mesh hears both ways"):
        launch.run(scenario=mesh, pack=2, out=tmp_path / "b", plots=False, rrd=False)
    r = subprocess.run(
        [sys.executable, "-m", "bridge.launch", "--pack", "-3", "--out", str(tmp_path / "c")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "--pack must be a number of vehicles per process" in r.stderr
    assert not (tmp_path / "a").exists() and not (tmp_path / "c").exists()


@pytest.mark.flight
@pytest.mark.parametrize(
    "scenario, vehicles, pack", [(None, 3, 2), (CHAIN, 6, 4)], ids=["star-3-in-packs-of-2", "chain-6-in-packs-of-4"]
)
def test_a_lockstep_pack_flies_the_same_flight_to_the_last_bit(tmp_path, scenario, vehicles, pack):
    # 2 s is three batches: the leader's pack waits on the others' batch reports, and in the
    # chain vehicle 5 (second pack) hears vehicle 4 (first pack)
    kw = dict(scenario=scenario, vehicles=vehicles, duration_s=2.0, plots=False, rrd=False)
    alone = launch.run(out=tmp_path / "alone", **kw)
    packed = launch.run(out=tmp_path / "packed", pack=pack, **kw)
    assert alone.returncode == 0 and packed.returncode == 0, (alone.error, packed.error)
    assert (tmp_path / "packed" / "trajectory.csv").read_bytes() == (tmp_path / "alone" / "trajectory.csv").read_bytes()
    assert packed.metrics["link_loss_total"] == 0 and packed.metrics["crashes"] == []
    assert packed.metrics["pack"] == pack and alone.metrics["pack"] == 0
    rep = json.loads((tmp_path / "packed" / f"vehicle{vehicles}.json").read_text())
    assert rep["pack"]["vehicles"] == list(range(pack + 1, vehicles + 1)) and rep["frames"] == 181
    assert sorted(p.name for p in (tmp_path / "packed").glob("pack*.log")) == [
        f"pack1-{pack}.log",
        f"pack{pack + 1}-{vehicles}.log",
    ]


@pytest.mark.flight
def test_a_lockstep_pack_meets_link_faults_as_the_process_pairs_do(tmp_path):
    # a lost throttle frame or state is asked for again: in a pack the sim that must answer
    # runs in the same loop, so it is served at once instead of waited for
    faulty = tmp_path / "faulty.toml"
    faulty.write_text(
        'name = "faulty"\nduration_s = 2.0\n[links.sim]\nloss = 0.05\nduplicate = 0.05\n'
        "[links.leader]\nloss = 0.1\ndelay_ms = 30.0\nduplicate = 0.05\n"
    )
    alone = launch.run(scenario=faulty, out=tmp_path / "alone", plots=False, rrd=False)
    packed = launch.run(scenario=faulty, out=tmp_path / "packed", pack=2, plots=False, rrd=False)
    assert alone.returncode == 0 and packed.returncode == 0, (alone.error, packed.error)
    assert (tmp_path / "packed" / "trajectory.csv").read_bytes() == (tmp_path / "alone" / "trajectory.csv").read_bytes()
    for i in (1, 2, 3):
        a, p = (json.loads((tmp_path / run / f"vehicle{i}.json").read_text())["links"] for run in ("alone", "packed"))
        assert p["sim"]["retries"] == a["sim"]["retries"] > 0
        assert {j: v["delivered"] for j, v in p["vehicle_in"].items()} == {
            j: v["delivered"] for j, v in a["vehicle_in"].items()
        }


@pytest.mark.flight
def test_a_realtime_pack_counts_every_vehicles_ticks(tmp_path):
    res = launch.run(
        realtime=True, duration_s=2.0, pack=2, gcs="none", api_port_base=0, out=tmp_path / "run", plots=False
    )
    assert res.returncode == 0, res.error
    rt = res.metrics["realtime"]
    assert rt["ticks"] == 3 * 180 and set(rt) >= {"missed_pct", "p99_lateness_ms", "max_lateness_ms", "ok"}
    for i in (1, 2, 3):
        sim = json.loads((tmp_path / "run" / f"sim{i}.json").read_text())
        assert sim["ticks"] == 180 and sim["frames"] == 180 and sim["pack"]["vehicles"] == ([1, 2] if i < 3 else [3])
    # every throttle frame the controllers sent reached their sims, the last one too
    assert res.metrics["link_loss_total"] == 0
    assert res.metrics["flown_s"] == pytest.approx(2.0, abs=0.02)
    # the leader's samples reach its pack-mate in memory (received as they were sent, to the
    # microsecond) and vehicle 3, in the other pack, through its socket: every one, both ways
    sent = stamps.unpack(
        json.loads((tmp_path / "run" / "vehicle1.json").read_text())["links"]["vehicle_out"]["send_us"]
    )
    links = {i: json.loads((tmp_path / "run" / f"vehicle{i}.json").read_text())["links"] for i in (2, 3)}
    heard = {i: links[i]["vehicle_in"]["1"] for i in (2, 3)}
    assert len(sent) == 181 and all(heard[i]["received"] == 181 for i in (2, 3))
    assert heard[2]["delivered"] == 181  # a pack-mate answers after its leader in every tick
    # The other pack ticks half a period later, on its own clock: on a loaded host the
    # leader's last tick can come after vehicle 3's last period, and then only that last
    # sample is received but never delivered (to a period that does not come).
    missing = set(range(181)) - set(heard[3]["delivered_frames"])
    assert missing <= {180} and len(missing) == links[3]["undelivered_at_end"] == 181 - heard[3]["delivered"]
    assert stamps.unpack(heard[2]["recv_us"]) == sent
    assert stamps.unpack(heard[3]["recv_us"]) != sent  # the kernel's receive stamps


@pytest.mark.flight
def test_a_realtime_pack_mate_heard_in_memory_gets_every_sample_the_last_too(tmp_path):
    # vehicle 2 follows vehicle 3, which answers after it in each tick: 3's sample of a tick
    # waits in 2's inbox for the next one, and the last for the end of the flight
    sc = dataclasses.replace(scenario_mod.load(), topology="follows", follows=(3, 1))
    res = launch.run(
        scenario=sc,
        realtime=True,
        duration_s=2.0,
        pack=3,
        gcs="none",
        api_port_base=0,
        out=tmp_path / "run",
        plots=False,
    )
    assert res.returncode == 0, res.error
    rep = {i: json.loads((tmp_path / "run" / f"vehicle{i}.json").read_text())["links"] for i in (1, 2, 3)}
    assert rep[3]["vehicle_out"]["sent"] == rep[1]["vehicle_out"]["sent"] == 181
    assert rep[2]["vehicle_in"]["3"]["received"] == rep[3]["vehicle_in"]["1"]["received"] == 181
    assert res.metrics["link_in_flight_at_end_total"] == 0


@pytest.mark.flight
def test_on_overrun_stop_ends_a_packed_flight_and_names_the_vehicle(tmp_path):
    # 20 ms of extra work per vehicle and 11.1 ms tick: no host keeps 90 Hz
    res = launch.run(
        realtime=True,
        duration_s=60.0,
        pack=3,
        gcs="none",
        api_port_base=0,
        out=tmp_path / "run",
        plots=False,
        rrd=False,
        tick_load_ms=20.0,
        on_overrun="stop",
    )
    assert res.returncode == 1 and "(--on-overrun stop): this host cannot hold 90 Hz for 3 vehicles" in res.error
    first = res.metrics["realtime"]["sustained_overrun"]
    assert first["vehicle"] in (1, 2, 3) and first["window_missed_pct"] > 10
    assert not res.metrics["realtime"]["ok"]
    for i in (1, 2, 3):  # the pack was stopped, and still wrote every vehicle's files
        rep = json.loads((tmp_path / "run" / f"vehicle{i}.json").read_text())
        assert rep["interrupted"] and rep["frames"] > 0


@pytest.mark.flight
def test_pymavlink_steers_a_packed_vehicle_on_its_own_port(tmp_path):
    base = free_udp_port()  # vehicle 3's API port; the fleet's base is two below
    run = tmp_path / "run"
    fleet = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bridge.launch",
            "--realtime",
            "--pack",
            "2",
            "--duration",
            "120",
            "--no-plots",
            "--no-rrd",
            "--gcs",
            "none",
            "--api-port-base",
            str(base - 2),
            "--out",
            str(run),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{base}", source_system=255, source_component=190)
    try:
        hb = conn.wait_heartbeat(timeout=60)
        assert hb is not None and conn.target_system == 3 and hb.get_srcComponent() == 1
        conn.mav.command_long_send(
            3, 1, M.MAV_CMD_DO_SET_MODE, 0, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3, 0, 0, 0, 0
        )
        ack = until_message(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_DO_SET_MODE)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        hb = until_message(conn, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 3)
        assert mavutil.mode_string_v10(hb) == "LOITER"
        t0 = until_message(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED").time_boot_ms
        # once it has stopped (4 s of simulated time), it stays put: 2 s later it is where it was
        here = until_message(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.time_boot_ms > t0 + 4000)
        later = until_message(
            conn, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.time_boot_ms > here.time_boot_ms + 2000
        )
        assert math.dist((here.x, here.y, here.z), (later.x, later.y, later.z)) < 0.1
    finally:
        conn.close()
        fleet.terminate()
        fleet.wait(60)
    for i in (1, 2, 3):  # stopped mid-flight: each vehicle's files are there, readable
        rep = json.loads((run / f"vehicle{i}.json").read_text())
        assert rep["interrupted"] and rep["frames"] > 0 and "pack" in rep
