"""Steer the leader of a realtime fleet with MAVSDK (pip mavsdk >= 4, the native binding).

    python -m bridge.launch --vehicles 3 --realtime --duration 300 &
    python examples/steer_with_mavsdk.py            # vehicle 1's API port, 14540

Connects to one vehicle's API port, reads its position, attitude and mode, flies a goto
20 m north, holds 5 s of simulated time, flies a 4-waypoint square mission, then 5 m north
again in offboard (position setpoints, which MAVSDK streams at 20 Hz) and holds. The
followers keep their slots off the leader throughout. Waits are on what the vehicle
reports, each bounded by `limit_s` of wall time.
"""

from __future__ import annotations

import math
import sys
import time

from aircraft import model as aircraft_model

M_PER_DEG = aircraft_model.load("gyro200_x8").world.radius_m * math.pi / 180.0  # the simulated planet


def _wait(what: str, predicate, limit_s: float):
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise TimeoutError(f"never happened within {limit_s:g} s: {what}")


def north_east_m(p, origin) -> tuple[float, float]:
    """Metres north and east of origin (MAVSDK Positions), on the simulated planet."""
    return (
        (p.latitude_deg - origin.latitude_deg) * M_PER_DEG,
        (p.longitude_deg - origin.longitude_deg) * M_PER_DEG * math.cos(math.radians(origin.latitude_deg)),
    )


def run(
    api_port: int = 14540,
    *,
    goto_north_m: float = 20.0,
    side_m: float = 8.0,
    mission_alt_m: float = 3.0,
    limit_s: float = 90.0,
) -> dict:
    """Fly the steering sequence; what was seen along the way, as a dict."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
    from mavsdk.plugins.offboard import Offboard, PositionNedYaw
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    seen: dict = {}
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpin://127.0.0.1:{api_port}")
        system = sdk.first_autopilot(limit_s)
        if system is None:
            raise TimeoutError(f"no vehicle on API port {api_port}")
        seen["system_id"] = system.get_system_id()
        tel, action, mission, offboard = Telemetry(system), Action(system), Mission(system), Offboard(system)
        seen["start"] = _wait("a position", lambda: p if abs((p := tel.position()).latitude_deg) > 1 else None, limit_s)
        # position and attitude come in separate messages: wait for each, not for the first
        seen["yaw_deg"] = _wait(
            "an attitude", lambda: a if math.isfinite((a := tel.attitude_euler()).yaw_deg) else None, limit_s
        ).yaw_deg
        _wait("armed, in formation", lambda: tel.armed() and tel.flight_mode() == FlightMode.FOLLOW_ME, limit_s)
        seen["first_mode"] = tel.flight_mode()

        here = tel.position()
        action.goto_location(
            here.latitude_deg + goto_north_m / M_PER_DEG, here.longitude_deg, here.absolute_altitude_m, float("nan")
        )
        _wait("mode goto", lambda: tel.flight_mode() == FlightMode.POSCTL, limit_s)
        seen["goto_mode"] = tel.flight_mode()
        _wait(
            "at the goto target",
            lambda: math.dist(north_east_m(tel.position(), here), (goto_north_m, 0.0)) < 0.2,
            limit_s,
        )
        seen["goto_error_m"] = math.dist(north_east_m(tel.position(), here), (goto_north_m, 0.0))

        action.hold()
        _wait("mode hold", lambda: tel.flight_mode() == FlightMode.HOLD, limit_s)
        t_hold = tel.attitude_euler().timestamp_us  # simulated time
        _wait("5 s of simulated time held", lambda: tel.attitude_euler().timestamp_us > t_hold + 5_000_000, limit_s)
        held = seen["held"] = tel.position()

        corners = [(side_m, 0.0), (side_m, side_m), (0.0, side_m), (0.0, 0.0)]
        east_per_deg = M_PER_DEG * math.cos(math.radians(held.latitude_deg))
        items = [
            MissionItem(
                latitude_deg=held.latitude_deg + n / M_PER_DEG,
                longitude_deg=held.longitude_deg + e / east_per_deg,
                relative_altitude_m=mission_alt_m,
                speed_m_s=3.0,
                is_fly_through=False,
                acceptance_radius_m=0.5,
            )
            for n, e in corners
        ]
        mission.upload_mission(MissionPlan(items))
        mission.start_mission()
        _wait("mode mission", lambda: tel.flight_mode() == FlightMode.MISSION, limit_s)
        _wait("the mission flown", mission.is_mission_finished, limit_s)
        seen["end"] = tel.position()
        seen["mission_end_error_m"] = math.dist(north_east_m(seen["end"], held), (0.0, 0.0))
        seen["downloaded_items"] = len(mission.download_mission().mission_items)
        seen["after_mission_mode"] = _wait(
            "hold after the mission", lambda: m if (m := tel.flight_mode()) == FlightMode.HOLD else None, limit_s
        )

        ned = tel.position_velocity_ned().position  # LOCAL_POSITION_NED: the scenario's frame
        target = (ned.north_m + 5.0, ned.east_m, ned.down_m)
        offboard.set_position_ned(PositionNedYaw(*target, yaw_deg=tel.attitude_euler().yaw_deg))
        offboard.start()
        _wait("mode offboard", lambda: tel.flight_mode() == FlightMode.OFFBOARD, limit_s)
        seen["offboard_mode"] = FlightMode.OFFBOARD

        def offboard_error() -> float:
            p = tel.position_velocity_ned().position
            return math.dist((p.north_m, p.east_m, p.down_m), target)

        _wait("at the offboard setpoint", lambda: offboard_error() < 0.2, limit_s)
        seen["offboard_error_m"] = offboard_error()
        offboard.stop()
        seen["final_mode"] = _wait(
            "hold after offboard", lambda: m if (m := tel.flight_mode()) == FlightMode.HOLD else None, limit_s
        )
        seen["systems"] = len(sdk.get_systems())  # the API port is one vehicle's
    finally:
        sdk.destroy()
    return seen


if __name__ == "__main__":
    out = run(int(sys.argv[1]) if len(sys.argv) > 1 else 14540)
    for k, v in out.items():
        print(f"{k}: {v}")
