"""The MAVLink mission protocol on the vehicle's side: upload, download, clear, set current.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT for each item in turn -> MISSION_ITEM_INT (or
MISSION_ITEM) -> MISSION_ACK. A repeated or out-of-order item is answered by asking again
for the one expected; a new MISSION_COUNT starts over. Download: MISSION_REQUEST_LIST ->
MISSION_COUNT, MISSION_REQUEST_INT / MISSION_REQUEST -> the item as uploaded. Only the
mission type MISSION is kept (fences and rally points: MAV_MISSION_UNSUPPORTED).

Items flown: NAV_WAYPOINT (param1 hold time s, param2 acceptance radius m (0: 0.5 m),
param4 yaw deg from north, NaN keeps it) in a global frame (deg, m above the ground); and
DO_CHANGE_SPEED (param2 m/s; -1 no change, -2 the default `cruise_m_s`), which sets the
speed from the next waypoint on. Anything else
is refused with MAV_MISSION_UNSUPPORTED, before the mission is replaced, and the vehicle's
mission stays as it was. MISSION_CURRENT and MISSION_ITEM_REACHED count in the items' own
sequence numbers.
"""

from __future__ import annotations

import math

from bridge import frames, mavlink_io
from bridge.mavlink_io import mavlink2 as M
from controllers import guidance
from controllers.params import ParamRefused
from nodes.gcs_commands import GLOBAL_FRAMES

DEFAULT_ACCEPT_M = 0.5


class MissionServer:
    def __init__(self, step, tangent: frames.LocalTangentFrame, mav, pack):
        self.step, self.tangent, self.mav, self._pack = step, tangent, mav, pack
        self.items: list = []  # the mission as uploaded: (seq, frame, command, p1..p4, x, y, z), x/y degE7
        self.seqs: list[int] = []  # the sequence number of each waypoint flown
        self._upload: dict | None = None  # {"count", "items", "peer"}
        self.status: str | None = None  # a reason to send as STATUSTEXT, after a refusal

    def index_of(self, seq: int) -> int | None:
        """The waypoint index of item `seq` (the next waypoint at or after it)."""
        for n, s in enumerate(self.seqs):
            if s >= seq:
                return n
        return None

    def handle(self, t: float, msg) -> list[bytes]:
        kind, mav = msg.get_type(), self.mav
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = getattr(msg, "mission_type", M.MAV_MISSION_TYPE_MISSION)
        self.status = None
        if mtype != M.MAV_MISSION_TYPE_MISSION and kind != "MISSION_ACK":
            self.status = "this vehicle keeps missions only: no fences or rally points"
            return [self._ack(peer, M.MAV_MISSION_UNSUPPORTED, mtype)]
        if kind == "MISSION_COUNT":
            if msg.count == 0:
                return [self._ack(peer, self._replace(t, []))]
            self._upload = {"count": msg.count, "items": [], "peer": peer}
            return [self._request(peer, 0)]
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            up = self._upload
            if up is None or up["peer"] != peer:
                return [self._ack(peer, M.MAV_MISSION_OPERATION_CANCELLED)]
            expected = len(up["items"])
            if msg.seq != expected:
                return [self._request(peer, expected)]
            x, y = (
                (msg.x, msg.y)
                if kind == "MISSION_ITEM_INT"
                else (mavlink_io.to_deg_e7(msg.x), mavlink_io.to_deg_e7(msg.y))
            )
            up["items"].append(
                (msg.seq, msg.frame, msg.command, msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z)
            )
            if len(up["items"]) < up["count"]:
                return [self._request(peer, len(up["items"]))]
            self._upload = None
            return [self._ack(peer, self._replace(t, up["items"]))]
        if kind == "MISSION_REQUEST_LIST":
            return [self._pack(mav.mission_count_encode(peer[0], peer[1], len(self.items), mtype))]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if not 0 <= msg.seq < len(self.items):
                return [self._ack(peer, M.MAV_MISSION_INVALID_SEQUENCE)]
            seq, frame, cmd, p1, p2, p3, p4, x, y, z = self.items[msg.seq]
            current = 1 if self.seqs and seq == self.seqs[min(self.step.guidance.current, len(self.seqs) - 1)] else 0
            if kind == "MISSION_REQUEST":
                return [
                    self._pack(
                        mav.mission_item_encode(
                            peer[0],
                            peer[1],
                            seq,
                            frame,
                            cmd,
                            current,
                            1,
                            p1,
                            p2,
                            p3,
                            p4,
                            mavlink_io.from_deg_e7(x),
                            mavlink_io.from_deg_e7(y),
                            z,
                            mtype,
                        )
                    )
                ]
            return [
                self._pack(
                    mav.mission_item_int_encode(
                        peer[0], peer[1], seq, frame, cmd, current, 1, p1, p2, p3, p4, x, y, z, mtype
                    )
                )
            ]
        if kind == "MISSION_CLEAR_ALL":
            if self.step.guidance.mode == "mission":
                self.step.command(t, guidance.SetMode("hold"))
            return [self._ack(peer, self._replace(t, []))]
        if kind == "MISSION_SET_CURRENT":
            index = self.index_of(msg.seq)
            if index is None:
                self.status = f"the mission has no waypoint at item {msg.seq}"
                return [self._ack(peer, M.MAV_MISSION_INVALID_SEQUENCE)]
            if self.step.guidance.mode == "mission":
                self.step.command(t, guidance.StartMission(index))
            else:
                self.step.guidance.current = index
            return [self.current_message()]
        return []  # MISSION_ACK from a client at the end of a download: nothing to answer

    def _replace(self, t: float, raw: list) -> int:
        """Turn the uploaded items into the vehicle's mission; the MAV_MISSION_RESULT."""
        flown, seqs, speed = [], [], None
        for seq, frame, cmd, p1, p2, _p3, p4, x, y, z in raw:
            if cmd == M.MAV_CMD_DO_CHANGE_SPEED:
                if p2 == -1:  # MAVLink's "no change"
                    continue
                if p2 == -2:  # MAVLink's "the default": [guidance] cruise_m_s
                    p2 = self.step.guidance.cfg.cruise_m_s
                if not (math.isfinite(p2) and p2 > 0):
                    self.status = (
                        f"mission item {seq}: DO_CHANGE_SPEED needs a speed > 0 m/s "
                        f"(or -1 no change, -2 the default), got {p2}"
                    )
                    return M.MAV_MISSION_INVALID_PARAM2
                speed = p2
                continue
            if cmd != M.MAV_CMD_NAV_WAYPOINT:
                self.status = f"mission item {seq}: only NAV_WAYPOINT and DO_CHANGE_SPEED are flown, not command {cmd}"
                return M.MAV_MISSION_UNSUPPORTED
            if frame not in GLOBAL_FRAMES:
                self.status = f"mission item {seq}: frame {frame} is not a global frame"
                return M.MAV_MISSION_UNSUPPORTED_FRAME
            p1 = 0.0 if math.isnan(p1) else p1  # MAVSDK leaves what it does not set NaN: the defaults
            p2 = 0.0 if math.isnan(p2) else p2
            if not all(math.isfinite(v) for v in (p1, p2, z)) or p1 < 0 or p2 < 0:
                self.status = f"mission item {seq}: hold time, acceptance radius and altitude must be finite and >= 0"
                return M.MAV_MISSION_INVALID_PARAM1
            r = self.tangent.enu_of_degrees(mavlink_io.from_deg_e7(x), mavlink_io.from_deg_e7(y), z)
            yaw = None if math.isnan(p4) else frames.yaw_enu_from_heading_deg(p4)
            flown.append(guidance.MissionItem(r, p1, p2 if p2 > 0 else DEFAULT_ACCEPT_M, yaw, speed))
            seqs.append(seq)
            speed = None
        try:
            self.step.command(t, guidance.SetMission(tuple(flown)))
        except (guidance.CommandRefused, ParamRefused) as exc:
            self.status = str(exc)
            return M.MAV_MISSION_DENIED
        self.items, self.seqs = list(raw), seqs
        return M.MAV_MISSION_ACCEPTED

    def _flown_seqs(self) -> list[int]:
        """Sequence numbers of the waypoints flown (a scenario's mission: 0, 1, ...)."""
        g = self.step.guidance
        return self.seqs if len(self.seqs) == len(g.mission) else list(range(len(g.mission)))

    def current_message(self) -> bytes:
        """MISSION_CURRENT: the item flown to, the number of items, and the mission's state."""
        g = self.step.guidance
        seqs = self._flown_seqs()
        n = len(self.items) if seqs is self.seqs else len(seqs)
        if not seqs:
            state, seq = M.MISSION_STATE_NO_MISSION, 0
        else:
            seq = seqs[min(g.current, len(seqs) - 1)]
            if g.mode == "mission":
                state = M.MISSION_STATE_ACTIVE
            elif g.mission_phase == "done":
                state = M.MISSION_STATE_COMPLETE
            else:
                state = M.MISSION_STATE_PAUSED if g.mission_phase != "idle" else M.MISSION_STATE_NOT_STARTED
        return self._pack(self.mav.mission_current_encode(seq, n, state, 1 if g.mode == "mission" else 0))

    def reached_message(self, index: int) -> bytes:
        seqs = self._flown_seqs()
        return self._pack(self.mav.mission_item_reached_encode(seqs[index] if index < len(seqs) else index))

    def _request(self, peer, seq: int) -> bytes:
        return self._pack(self.mav.mission_request_int_encode(peer[0], peer[1], seq, M.MAV_MISSION_TYPE_MISSION))

    def _ack(self, peer, result: int, mtype: int = M.MAV_MISSION_TYPE_MISSION) -> bytes:
        return self._pack(self.mav.mission_ack_encode(peer[0], peer[1], result, mtype))
