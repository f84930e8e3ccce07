"""The controller node's two flight loops.

- Lockstep: each frame k is the sim's state after k periods; the node answers it with
  frame k's throttles and the sim steps only then. In a lane (bridge/lanes.py) a vehicle
  flies a batch of periods per turn and the leader sends the batch's samples together.
- Realtime: the sim steps on its own 90 Hz clock; the node answers each state it gets,
  and the latest throttle wins.
"""

from __future__ import annotations

import time

from bridge import lanes, mavlink_io, xplane
from nodes.simlink import GIVE_UP_S, LinkTimeout

END_GRACE_S = 0.1  # realtime: how long a vehicle listens for the last samples of those it hears
GCS_POLL_EVERY = 9  # frames between ground-station polls (0.1 s at 90 Hz; MAVSDK waits 0.5 s for an ACK)


def fly_lockstep(node, lane: lanes.Member | None = None) -> None:
    """The whole flight in lockstep; with a lane, batch by batch in turns."""
    node.cpu0 = time.process_time()
    node.lane = lane
    node.simlink.subscribe()
    last = node.sc.periods
    step = lane.batch if lane else last + 1
    leader = node.i == 1
    sends = bool(node.out.followers)
    if lane:  # a batch's samples come in one datagram
        node.inp.bufsize = max(node.inp.bufsize, lane.batch * mavlink_io.LPN_PACKET_MAX)
    for n, start in enumerate(range(0, last + 1, step)):
        end = min(last, start + step - 1)
        if lane:
            t0 = time.perf_counter()
            if leader:
                lane.reports.wait(lane.followers, n - lanes.AHEAD + 1)
            else:
                node.inp.wait_batch(end)  # the whole batch's samples are here: no waiting in turn
            lane.turn.take()
            node.timing["lane_wait"] += time.perf_counter() - t0
        for k in range(start, end + 1):
            lockstep_period(node, k, last, lane is None)
        if lane:
            lane.turn.give()
            if sends:
                t0 = time.perf_counter()
                node.out.publish()
                node.timing["leader_link"] += time.perf_counter() - t0
            if not leader:
                lane.reports.report(node.i, n)
    node.inp.finish(last)


def lockstep_period(node, k: int, last: int, publish: bool) -> None:
    """Frame k: the leader's position goes out at once when `publish`, else with its batch
    (a lane's, or a pack's: sil/pack.py)."""
    s = node.simlink.state_for(k)
    if node.inp.hears:
        t0 = time.perf_counter()
        node.inp.lockstep_frame(k)
        node.timing["leader_link"] += time.perf_counter() - t0
    out, r_d, t = node.control(k, s)
    if k < last:
        node.simlink.send_throttles(k, out.throttles)  # first: the sim steps while we do the rest
    if node.out.followers:
        t0 = time.perf_counter()
        node.out.position(k, node.told(k, s))
        if publish:
            node.out.publish()
        node.timing["leader_link"] += time.perf_counter() - t0
    node.log(k, s, out, r_d, t)
    if k % GCS_POLL_EVERY == 0:
        node.gcs.poll()


def fly_realtime(node) -> None:
    """Answer every new state of the sim's own clock until the flight's last period."""
    node.cpu0 = time.process_time()
    node.simlink.subscribe()
    silent_since = time.monotonic()
    while True:
        s = node.simlink.recv(0.5)
        if s is None:
            if time.monotonic() - silent_since > GIVE_UP_S:
                raise LinkTimeout(
                    f"vehicle {node.i}: sim node {node.sim[0]}:{node.sim[1]} silent for {GIVE_UP_S:.0f} s"
                )
            node.simlink.subscribe()
            continue
        silent_since = time.monotonic()
        if answer(node, s):
            if node.inp.hears:
                node.inp.drain(END_GRACE_S)  # the last samples may still be on their way
            return


def answer(node, s, vehicle_sockets: bool = True) -> bool:
    """Realtime: answer the sim's state s (its throttles, the samples to those who hear this
    vehicle, the row, the ground station) unless it is no newer than the last one answered
    (counted stale). True once it was the flight's last period. `vehicle_sockets` False: the
    samples of the vehicles heard are read from the in-memory inbox only (a pack whose
    member hears only pack-mates reads its socket, where only strangers write, every few ticks)."""
    if s.t <= node.answered_t:
        node.faults["stale_state"] += 1
        return False
    node.answered_t = s.t
    k = xplane.frame_index(s.t, node.rate)
    node.simlink.received(k)
    if node.out.followers:
        node.out.position(k, node.told(k, s))
        node.out.publish()
    if node.inp.hears:
        node.inp.own_t = s.t
        node.inp.realtime(vehicle_sockets)
    out, r_d, t = node.control(k, s)
    node.simlink.send_throttles(k, out.throttles)
    node.log(k, s, out, r_d, t)
    if k >= node.poll_at:  # every GCS_POLL_EVERY frames, even when the clock skipped some
        node.gcs.poll()
        node.poll_at = k + GCS_POLL_EVERY
    return k >= node.sc.periods
