"""The sim node's frame discipline and its X-Plane services, driven in-process over loopback."""

import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bridge import xplane
from nodes.fdm import Multirotor
from nodes.simnode import SimNode


@pytest.fixture
def node(udp_pair):
    sim_sock, client = udp_pair
    fdm = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9)
    n = SimNode(fdm, sim_sock, control_rate_hz=90.0, lockstep=True, log=lambda m: None)
    return n, client, sim_sock.getsockname()


def _send(n, client, packet):
    n.handle(packet, client.getsockname())


def _state(client):
    buf, _ = client.recvfrom(4096)
    return xplane.decode_state(buf)


def test_dsel_answers_with_frame_zero_and_each_frame_steps_once(node):
    n, client, _ = node
    _send(n, client, b"DSEL\x00" + struct.pack("<6i", 1, 16, 17, 20, 21, 26))
    assert _state(client).t == 0.0
    h = n.fdm.model.hover_throttle
    for k in range(3):
        _send(n, client, xplane.encode_throttles((h,) * 8, k / 90))
        assert xplane.frame_index(_state(client).t, 90) == k + 1
    assert n.k == 3 and n.fdm.steps == 12  # 4 FDM steps of 1/360 s per frame


def test_repeated_frame_is_answered_again_without_stepping(node):
    n, client, _ = node
    _send(n, client, b"DSEL\x00" + struct.pack("<i", 21))
    _state(client)
    frame0 = xplane.encode_throttles((0.1,) * 8, 0.0)
    _send(n, client, frame0)
    first = _state(client)
    _send(n, client, frame0)  # as if our reply had been lost
    again = _state(client)
    assert again.t == first.t and n.k == 1 and n.counts["repeated_frames"] == 1


def test_out_of_order_frame_is_dropped_and_counted(node):
    n, client, _ = node
    _send(n, client, b"DSEL\x00" + struct.pack("<i", 21))
    _state(client)
    _send(n, client, xplane.encode_throttles((0.1,) * 8, 5 / 90))
    assert n.k == 0 and n.faults["frame_out_of_order"] == 1


def test_throttles_outside_unit_interval_are_clipped(node):
    n, client, _ = node
    _send(n, client, xplane.encode_throttles((1.5, -0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3)))
    assert n.throttles[:2] == [1.0, 0.0] and n.faults["throttle_clipped"] == 1


def test_dref_sets_one_rotor_throttle(node):
    n, client, _ = node
    _send(n, client, xplane.encode_dref("sim/flightmodel/engine/ENGN_thro_use[2]", 0.5))
    assert n.throttles[2] == 0.5 and n.throttles[0] == pytest.approx(n.fdm.model.hover_throttle)
    _send(n, client, xplane.encode_dref("sim/flightmodel/engine/ENGN_thro_use", 0.25))
    assert n.throttles == [0.25] * 8


def test_rref_subscription_replies_at_the_asked_rate(node):
    n, client, _ = node
    _send(n, client, xplane.encode_rref_request(45, 3, "sim/flightmodel/position/elevation"))
    for k in range(4):
        _send(n, client, xplane.encode_throttles((n.fdm.model.hover_throttle,) * 8, k / 90))
    replies = []
    client.settimeout(0.2)
    try:
        while True:
            replies.append(xplane.decode_rref_reply(client.recvfrom(4096)[0]))
    except TimeoutError:
        pass
    assert len(replies) == 2  # 45 Hz of 90 Hz frames: every second frame
    assert replies[0][0][0] == 3 and replies[0][0][1] == pytest.approx(2.0, abs=0.01)
    _send(n, client, xplane.encode_rref_request(0, 3, "sim/flightmodel/position/elevation"))
    assert n.rrefs[client.getsockname()] == {}


def test_unknown_packets_and_datarefs_are_counted_not_fatal(node):
    n, client, _ = node
    _send(n, client, b"HELLO")
    _send(n, client, xplane.encode_rref_request(10, 1, "sim/nothing/here"))
    _send(n, client, xplane.encode_dref("sim/cockpit/radios/com1_freq_hz", 1.0))
    _send(n, client, b"DATA\x00" + b"\x01" * 7)
    assert n.faults["unknown_packet"] == 1 and n.faults["unknown_dataref"] == 2 and n.faults["data_length"] == 1
    assert n.k == 0


def test_inconsistent_rates_fail_fast(udp_pair):
    fdm = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=0.0, origin_lon_deg=0.0, fdm_rate_hz=400.0)
    with pytest.raises(ValueError, match="integer multiple"):
        SimNode(fdm, udp_pair[0], control_rate_hz=90.0, lockstep=True)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.one_of(
        st.binary(max_size=600),
        st.builds(
            lambda head, body: head + body,
            st.sampled_from([b"DATA\x00", b"RREF\x00", b"DREF\x00", b"DSEL\x00", b"DATA*"]),
            st.binary(max_size=600),
        ),
    )
)
def test_any_datagram_is_handled_without_raising(node, buf):
    n, client, _ = node
    n.owner = client.getsockname()  # the controller the launcher named: only it may step the vehicle
    k = n.k
    n.handle(buf, ("127.0.0.1", 9))  # a stranger: nothing it sends may step the vehicle
    assert n.k == k
    n.handle(buf, client.getsockname())  # the owner: at most one frame per datagram, and no exception
    assert n.k in (k, k + 1)


def test_the_lockstep_fast_path_does_what_handle_does(udp_pair):
    """Two sim nodes, one fed through its fast path, one through handle(): the same state
    packets (the real-time stamp aside), counts and link statistics; frames the fast path
    refuses (a throttle outside [0, 1], a repeat, a stranger) fall through to handle()."""
    sim_sock, client = udp_pair
    nodes = []
    for _ in range(2):
        fdm = Multirotor((0.0, 0.0, 2.0), origin_lat_deg=-23.2, origin_lon_deg=-45.9)
        n = SimNode(fdm, sim_sock, control_rate_hz=90.0, lockstep=True, log=lambda m: None)
        n.owner = client.getsockname()
        n.handle(b"DSEL\x00" + struct.pack("<6i", 1, 16, 17, 20, 21, 26), client.getsockname())
        client.recvfrom(4096)
        nodes.append(n)
    fast, slow = nodes
    h = fast.fdm.model.hover_throttle
    frames = [xplane.encode_throttles((h + 0.01 * (k % 3),) * 8, k / 90) for k in range(5)]
    frames.insert(3, frames[2])  # a repeat
    frames.append(xplane.encode_throttles((1.5,) + (h,) * 7, 5 / 90))  # clipped: the general path
    frames.append(xplane.encode_throttles((h,) * 8, 6 / 90))
    for f in frames:
        for n, use_fast in ((fast, True), (slow, False)):
            if not (use_fast and n._lockstep_frame(f, client.getsockname())):
                n.handle(f, client.getsockname())
            n.state_bytes = client.recvfrom(4096)[0]

        def strip(b):  # record 1's first value is the real time
            return b[:9] + b[13:]

        assert strip(fast.state_bytes) == strip(slow.state_bytes)
    assert fast.k == slow.k == 7
    assert fast.counts == slow.counts and fast.faults == slow.faults

    def link(n):
        return {k: (v if not isinstance(v, dict) else sorted(v)) for k, v in n.links[client.getsockname()].items()}

    assert link(fast) == link(slow)
    assert fast._lockstep_frame(frames[-1], ("127.0.0.1", 9)) is False  # a stranger: handle() counts it


def test_a_diverged_fdm_holds_the_vehicle_at_rest_and_the_fleet_flies_on(node, monkeypatch):
    from nodes.fdm import FdmDiverged
    from sil import runfolder

    n, client, _ = node
    _send(n, client, b"DSEL\x00" + struct.pack("<6i", 1, 16, 17, 20, 21, 26))
    _state(client)
    h = n.fdm.model.hover_throttle
    for k in range(3):
        _send(n, client, xplane.encode_throttles((h,) * 8, k / 90))
        good = _state(client)

    def diverged():
        raise FdmDiverged("JSBSim diverged at t = 0.0333 s")

    monkeypatch.setattr(n.fdm, "flat_state", diverged)
    for k in range(3, 6):  # the lockstep frames go on, answered with the held state
        _send(n, client, xplane.encode_throttles((h,) * 8, k / 90))
        held = _state(client)
        assert xplane.frame_index(held.t, 90) == k + 1
        assert held.r == pytest.approx(good.r, abs=1e-3) and held.v == (0.0, 0.0, 0.0)
    assert n.diverged_at_s == pytest.approx(4 / 90) and n.fdm.steps == 16  # found after frame 4, not stepped after it
    rep = n.report()
    assert rep["diverged_at_s"] == n.diverged_at_s
    crashes = runfolder.crashes([{"events": []}, {"events": []}], [{"diverged_at_s": None}, rep])
    assert crashes == [
        {
            "t_s": n.diverged_at_s,
            "event": "crash",
            "vehicle": 2,
            "why": "its FDM diverged (the state left any physical range)",
        }
    ]
    named = [{"events": [{"t_s": 0.02, "event": "crash", "vehicle": 2, "why": "tilt 95 deg, past 90"}]}]
    assert runfolder.crashes([{"events": []}] + named, [None, rep]) == named[0]["events"]  # one crash a vehicle
