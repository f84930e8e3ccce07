"""Sensor readings on the sim link: controllers.sensors.Readings <-> the X-Plane records
that carry them (bridge/xplane.py lists the records, their units and axes).

The sim node appends `records(readings)` to its state packet; the controller node turns a
state's records back into Readings with `readings(t, records)`. float32 on the wire: the
readings the controller gets are the sim's rounded to float32 (sub-mm for positions within
a few km of the origin), the same in every run.
"""

from __future__ import annotations

import math

from bridge import frames, xplane
from controllers.sensors import Baro, Gnss, Imu, Mag, Mocap, Readings


def records(rd: Readings, g0_m_s2: float) -> bytes:
    """The readings as sensor records (those present)."""
    rec: dict[int, tuple[float, ...]] = {}
    NV = xplane.NO_VALUE
    if rd.imu is not None:
        fx, fy, fz = frames.flu_to_frd(rd.imu.f)
        rec[xplane.REC_GLOAD] = (NV, NV, NV, NV, -fz / g0_m_s2, fx / g0_m_s2, fy / g0_m_s2)
        rec[xplane.REC_GYRO] = frames.flu_to_frd(rd.imu.w)
    g = rd.gnss
    if g is not None:
        rec[xplane.REC_GNSS] = (*g.r, *g.v, float(g.fix_type), rd.t - g.t_valid)
        rec[xplane.REC_GNSS_INFO] = (g.eph_m, g.epv_m, float(g.satellites), g.hdop, g.vdop, g.vel_sigma_m_s)
    if rd.baro is not None:
        rec[xplane.REC_BARO] = (rd.baro.height_m,)
    if rd.mag is not None:
        rec[xplane.REC_MAG] = frames.flu_to_frd(rd.mag.field_t)
    m = rd.mocap
    if m is not None:
        rec[xplane.REC_MOCAP] = (*m.r, *m.q, rd.t - m.t_valid)
    return xplane.encode_records(rec)


def readings(t: float, rec: dict[int, tuple[float, ...]] | None, g0_m_s2: float) -> Readings:
    """The Readings a state packet's sensor records carry (t: the state's time, s)."""
    if not rec:
        return Readings(t)
    imu = gnss = baro = mag = mocap = None
    if xplane.REC_GLOAD in rec and xplane.REC_GYRO in rec:
        gl = rec[xplane.REC_GLOAD]
        f = frames.frd_to_flu((gl[5] * g0_m_s2, gl[6] * g0_m_s2, -gl[4] * g0_m_s2))
        g = rec[xplane.REC_GYRO]
        imu = Imu(f, frames.frd_to_flu((g[0], g[1], g[2])))
    if xplane.REC_GNSS in rec:
        v = rec[xplane.REC_GNSS]
        i = rec.get(xplane.REC_GNSS_INFO, (99.99, 99.99, 0.0, 99.99, 99.99, 99.99))
        gnss = Gnss(
            t - v[7], (v[0], v[1], v[2]), (v[3], v[4], v[5]), int(v[6]), i[0], i[1], int(i[2]), i[3], i[4], i[5]
        )
    if xplane.REC_BARO in rec:
        baro = Baro(rec[xplane.REC_BARO][0])
    if xplane.REC_MAG in rec:
        b = rec[xplane.REC_MAG]
        mag = Mag(frames.frd_to_flu((b[0], b[1], b[2])))
    if xplane.REC_MOCAP in rec:
        v = rec[xplane.REC_MOCAP]
        n = math.sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]) or 1.0
        mocap = Mocap(t - v[7], (v[0], v[1], v[2]), (v[3] / n, v[4] / n, v[5] / n, v[6] / n))
    return Readings(t, imu, gnss, baro, mag, mocap)
