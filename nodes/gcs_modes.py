"""The vehicle's modes as HEARTBEAT carries them: PX4's custom-mode encoding.

MAVSDK decodes custom_mode the PX4 way for any autopilot but ArduPilot, and pymavlink
(MAVProxy) and QGroundControl do so for MAV_AUTOPILOT_PX4, so the node announces itself as
PX4 and uses PX4's numbers; the three clients then name the same mode:

| mode      | PX4 main / sub mode      | MAVSDK flight_mode | MAVProxy  |
|-----------|--------------------------|--------------------|-----------|
| formation | AUTO / FOLLOW_TARGET     | FOLLOW_ME          | FOLLOWME  |
| hold      | AUTO / LOITER            | HOLD               | LOITER    |
| goto      | POSCTL                   | POSCTL             | POSCTL    |
| mission   | AUTO / MISSION           | MISSION            | MISSION   |
| offboard  | OFFBOARD                 | OFFBOARD           | OFFBOARD  |
| land      | AUTO / LAND              | LAND               | LAND      |

custom_mode = main << 16 | sub << 24 (px4_custom_mode.h). DO_SET_MODE takes param1 = base
mode with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 = main, param3 = sub, as PX4's does.
"""

from __future__ import annotations

from bridge.mavlink_io import mavlink2 as M

AUTO, POSCTL, OFFBOARD = 4, 3, 6  # PX4_CUSTOM_MAIN_MODE_*
LOITER, MISSION, LAND, FOLLOW_TARGET = 3, 4, 6, 8  # PX4_CUSTOM_SUB_MODE_AUTO_*

PX4 = {
    "formation": (AUTO, FOLLOW_TARGET),
    "hold": (AUTO, LOITER),
    "goto": (POSCTL, 0),
    "mission": (AUTO, MISSION),
    "offboard": (OFFBOARD, 0),
    "land": (AUTO, LAND),
}
_BY_NUMBERS = {v: k for k, v in PX4.items()}
AUTOPILOT = M.MAV_AUTOPILOT_PX4


def custom_mode(mode: str) -> int:
    main, sub = PX4[mode]
    return main << 16 | sub << 24


def base_mode(mode: str, armed: bool) -> int:
    """HEARTBEAT base_mode: custom mode on, armed or not, auto or guided as PX4 sets them."""
    flags = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
    flags |= M.MAV_MODE_FLAG_GUIDED_ENABLED if mode in ("goto", "offboard") else M.MAV_MODE_FLAG_AUTO_ENABLED
    return flags | (M.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)


def from_set_mode(base: float, main: float, sub: float) -> str | None:
    """The mode DO_SET_MODE's (param1, param2, param3) asks for, or None if it is none of ours."""
    if not int(base) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return None
    main_i, sub_i = int(main), int(sub)
    if main_i != AUTO:
        sub_i = 0
    return _BY_NUMBERS.get((main_i, sub_i))


def from_custom_mode(custom: int) -> str | None:
    """The mode of a HEARTBEAT's custom_mode (for SET_MODE and for tests)."""
    return from_set_mode(M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, (custom >> 16) & 0xFF, (custom >> 24) & 0xFF)
