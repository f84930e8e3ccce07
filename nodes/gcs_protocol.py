"""The MAVLink a vehicle speaks with a ground station: what it takes, what it does, what it sends.

These tables are the single list. The ground-station link (nodes/gcs.py) answers the
messages of MESSAGES_IN and ignores every other; docs/ground-station.md's reference is
rendered from them (python -m analysis.docref); tests/test_docs_reference.py sends every
MAV_CMD of the dialect and holds COMMANDS to what is answered UNSUPPORTED and what is not.
Parameters are named as MAVLink's common.xml names them (p1..p7; COMMAND_INT's x, y, z are
p5, p6, p7).
"""

from __future__ import annotations

from bridge.mavlink_io import mavlink2 as M

MESSAGES_IN: dict[str, str] = {
    "COMMAND_LONG": "a command (below); exactly one COMMAND_ACK to the sender, and a refusal's reason as STATUSTEXT",
    "COMMAND_INT": "the same, positions in degE7",
    "SET_MODE": "the mode (base mode with CUSTOM_MODE_ENABLED, PX4 custom_mode); a COMMAND_ACK",
    "PARAM_REQUEST_LIST": "every parameter as PARAM_VALUE",
    "PARAM_REQUEST_READ": "one parameter, by index or name",
    "PARAM_SET": "writes a writable parameter, range-checked; PARAM_VALUE with the value in force",
    "MISSION_COUNT": "starts an upload: MISSION_REQUEST_INT for each item, MISSION_ACK after the last",
    "MISSION_ITEM_INT": "an uploaded item",
    "MISSION_ITEM": "an uploaded item (float lat/lon)",
    "MISSION_REQUEST_LIST": "starts a download: MISSION_COUNT",
    "MISSION_REQUEST_INT": "one item as uploaded, as MISSION_ITEM_INT",
    "MISSION_REQUEST": "one item as uploaded, as MISSION_ITEM",
    "MISSION_CLEAR_ALL": "clears the mission (a vehicle flying it holds); MISSION_ACK",
    "MISSION_SET_CURRENT": "the item to fly next; MISSION_CURRENT",
    "MISSION_ACK": "the end of a download: nothing to answer",
    "SET_POSITION_TARGET_LOCAL_NED": "an offboard setpoint (frame LOCAL_NED): position, velocity or both, and yaw",
    "SET_POSITION_TARGET_GLOBAL_INT": "an offboard setpoint (GLOBAL_INT, GLOBAL_RELATIVE_ALT_INT)",
}

# command id -> (its parameters as MAVLink defines them, and what the vehicle does)
COMMANDS: dict[int, tuple[str, str]] = {
    M.MAV_CMD_DO_SET_MODE: (
        "p1 base mode (CUSTOM_MODE_ENABLED), p2 PX4 main mode, p3 PX4 sub mode",
        "the mode; any other is DENIED, naming the six",
    ),
    M.MAV_CMD_DO_REPOSITION: (
        "p1 speed m/s (-1 or NaN: keep), p4 yaw deg from north (NaN: keep), p5 lat, p6 lon "
        "(deg, or degE7 in COMMAND_INT; NaN or 0: here), p7 alt m (NaN: keep)",
        "goto; global frames only",
    ),
    M.MAV_CMD_DO_CHANGE_SPEED: (
        "p1 speed type (0 airspeed, 1 ground speed: both the horizontal speed; 2 and 3, "
        "climb and descent, are DENIED), p2 speed m/s (-1 no change, -2 the default), "
        "p3 throttle (ignored)",
        "in formation the leader's path speed, ramped over 2 s (default: the scenario's "
        "path speed); otherwise the goto and mission speed, the move under way re-timed "
        "(default: [guidance] cruise_m_s)",
    ),
    M.MAV_CMD_NAV_LOITER_UNLIM: ("none used", "hold"),
    M.MAV_CMD_DO_PAUSE_CONTINUE: ("p1 0 pause, 1 continue", "0: hold; 1: the mission from where it was"),
    M.MAV_CMD_NAV_LAND: ("p5 lat, p6 lon NaN or 0 (it lands where it is)", "land, then disarm on the ground"),
    M.MAV_CMD_MISSION_START: ("p1 first item (0: the first)", "the mission"),
    M.MAV_CMD_COMPONENT_ARM_DISARM: ("p1 1 arm, 0 disarm", "arms on the ground; disarming in the air is DENIED"),
    M.MAV_CMD_REQUEST_MESSAGE: (
        "p1 message id",
        "that message: any streamed one, HOME_POSITION, MISSION_CURRENT, AUTOPILOT_VERSION",
    ),
    M.MAV_CMD_SET_MESSAGE_INTERVAL: (
        "p1 message id, p2 interval us (0 the default, -1 off)",
        "the stream's rate, for a streamed message",
    ),
    M.MAV_CMD_GET_MESSAGE_INTERVAL: ("p1 message id", "MESSAGE_INTERVAL with the stream's interval (-1: off)"),
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: (
        "p1 1",
        "AUTOPILOT_VERSION: MAVLink 2, float params, COMMAND_INT, "
        "MISSION_INT, SET_POSITION_TARGET_LOCAL_NED / GLOBAL_INT",
    ),
}

# message -> (default rate, what it carries); the node's rates are nodes/gcs.py's
STREAMED: dict[str, tuple[str, str]] = {
    "HEARTBEAT": (
        "1 Hz, and at once on a change of mode",
        "MAV_TYPE by rotor count, MAV_AUTOPILOT_PX4, armed, the mode as PX4's custom_mode",
    ),
    "SYS_STATUS": ("1 Hz", "sensors present, enabled and healthy"),
    "ATTITUDE": ("10 Hz", "roll, pitch, yaw (NED) and rates; with sensors, the estimate's"),
    "LOCAL_POSITION_NED": ("10 Hz", "position and velocity in the scenario's frame, NED; with sensors, the estimate's"),
    "GLOBAL_POSITION_INT": (
        "10 Hz",
        "lat, lon, altitude (above the ground and relative), velocity, heading; with sensors, the estimate's",
    ),
    "HOME_POSITION": ("1 Hz", "where the vehicle started"),
    "EXTENDED_SYS_STATE": ("1 Hz", "landed state"),
    "GPS_RAW_INT": (
        "10 Hz",
        "truth: a 3D fix of the vehicle's position; with sensors, the GNSS model's newest fix (fix type, "
        "HDOP/VDOP, h_acc/v_acc, satellites, its noisy position)",
    ),
    "MISSION_CURRENT": ("1 Hz while there is a mission", "the current item, the total, the mission's state"),
    "HIGHRES_IMU": (
        "10 Hz, with sensors only",
        "the IMU's specific force and rates (body FRD), the magnetometer (gauss) and the barometer "
        "(pressure, height); `fields_updated` says which",
    ),
    "ESTIMATOR_STATUS": (
        "10 Hz, with sensors only",
        "the filter's flags, innovation test ratios (> 1: rejected) and 1-sigma accuracies",
    ),
}

REPLIES: dict[str, str] = {
    "COMMAND_ACK": "one per COMMAND_LONG, COMMAND_INT and SET_MODE, with the true result",
    "STATUSTEXT": "refusals' reasons, mode changes, crashes, motor failures, leader lost and back (50-character chunks)",
    "PARAM_VALUE": "answers to PARAM_REQUEST_LIST, PARAM_REQUEST_READ and PARAM_SET",
    "MISSION_REQUEST_INT": "during an upload",
    "MISSION_ACK": "the end of an upload, a clear, or a refusal",
    "MISSION_COUNT": "the start of a download",
    "MISSION_ITEM_INT": "a downloaded item (MISSION_ITEM to MISSION_REQUEST)",
    "MISSION_ITEM_REACHED": "a waypoint reached",
    "MESSAGE_INTERVAL": "the answer to GET_MESSAGE_INTERVAL",
    "AUTOPILOT_VERSION": "capabilities",
}
