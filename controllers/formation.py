"""Leader-follower formation strategy (Eqs. 29-31) for any number of vehicles.

Vehicle 1 leads and tracks r_rd(t) = [lambda t, 0, h] (Eq. 31, ENU: it flies east).
Follower q tracks the leader's measured position plus its slot rho_d^q (Eq. 30).
With 3 vehicles the slots are the paper's triangle; with more, a V that extends it row
by row: row k holds vehicles 2k and 2k+1 at (-k eta, -k gamma, 0) and (-k eta, +k gamma, 0).
"""

from __future__ import annotations

from dataclasses import dataclass

from bridge.frames import Vec3


@dataclass(frozen=True)
class FormationSpec:
    speed_m_s: float = 0.5  # lambda
    altitude_m: float = 2.0  # h
    eta_m: float = 2.6  # longitudinal spacing
    gamma_m: float = 1.5  # transversal spacing


def slot(vehicle: int, spec: FormationSpec) -> Vec3:
    """rho_d for vehicle number `vehicle` (1 = leader), m, ENU."""
    if vehicle < 1:
        raise ValueError(f"vehicle numbers start at 1, got {vehicle}")
    if vehicle == 1:
        return (0.0, 0.0, 0.0)
    row = vehicle // 2
    side = -1.0 if vehicle % 2 == 0 else 1.0
    return (-row * spec.eta_m, side * row * spec.gamma_m, 0.0)


def leader_reference(t: float, spec: FormationSpec) -> tuple[Vec3, Vec3]:
    """r_rd(t) and its rate (Eq. 31): a straight line east at lambda, altitude h."""
    return (spec.speed_m_s * t, 0.0, spec.altitude_m), (spec.speed_m_s, 0.0, 0.0)


def desired_slot(vehicle: int, t: float, spec: FormationSpec) -> Vec3:
    """r_rd(t) + rho_d^i: where vehicle i should be in the desired formation (Eq. 32)."""
    r, _ = leader_reference(t, spec)
    s = slot(vehicle, spec)
    return (r[0] + s[0], r[1] + s[1], r[2] + s[2])


def extrapolate(r: Vec3, v: Vec3, age_s: float) -> Vec3:
    """A leader sample `age_s` old, carried forward to now with its velocity (m, ENU).

    LOCAL_POSITION_NED carries the velocity and the time of its sample, so a follower need
    not lag a moving leader by v * (link delay). Exact for the leader's straight line.
    """
    return (r[0] + v[0] * age_s, r[1] + v[1] * age_s, r[2] + v[2] * age_s)


def command(vehicle: int, t: float, spec: FormationSpec, leader_r: Vec3 | None = None,
            leader_v: Vec3 | None = None) -> tuple[Vec3, Vec3]:
    """Position command r_d and its rate for vehicle i (Eqs. 29-30).

    The leader's command is the reference; a follower's is the leader's measured position
    (and velocity) plus its slot, so followers need leader_r and leader_v.
    """
    if vehicle == 1:
        return leader_reference(t, spec)
    if leader_r is None or leader_v is None:
        raise ValueError(f"follower {vehicle} needs the leader's position and velocity")
    s = slot(vehicle, spec)
    return (leader_r[0] + s[0], leader_r[1] + s[1], leader_r[2] + s[2]), leader_v
