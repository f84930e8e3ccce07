"""Axis conventions and the conversions between them: the one module that owns frames
(X-Plane's own OpenGL axes belong to its wire format, in bridge/xplane.py).

- ENU: the paper's reference frame S_R, Z up. X east, Y north, Z up, origin O on the
  ground. All controller and analysis code works in it.
- FLU: the paper's body frame S_B. X forward, Y left, Z up (the thrust axis).
- NED / FRD: JSBSim's and MAVLink's local frame (north, east, down) and body frame
  (forward, right, down).
- Geodetic positions on the simulated spherical planet (aircraft/paper_world.xml).

Rotation matrices are 3x3 nested tuples, row-major, mapping body vectors into the world.
"""

import math

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


def enu_to_ned(v: Vec3) -> Vec3:
    """(east, north, up) -> (north, east, down). Positions or velocities."""
    return (v[1], v[0], -v[2])


def ned_to_enu(v: Vec3) -> Vec3:
    """(north, east, down) -> (east, north, up)."""
    return (v[1], v[0], -v[2])


def flu_to_frd(v: Vec3) -> Vec3:
    """Body (forward, left, up) -> (forward, right, down); also for rates and torques."""
    return (v[0], -v[1], -v[2])


frd_to_flu = flu_to_frd  # the map is its own inverse


def euler_ned_to_matrix(phi: float, theta: float, psi: float) -> Mat3:
    """Aerospace Z-Y-X Euler angles (rad, NED/FRD) -> R mapping FRD vectors into NED."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (
        (ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
        (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
        (-st, sf * ct, cf * ct),
    )


def matrix_ned_to_euler(r: Mat3) -> Vec3:
    """R (FRD into NED) -> (phi, theta, psi) in rad, psi in [0, 2 pi)."""
    theta = -math.asin(max(-1.0, min(1.0, r[2][0])))
    phi = math.atan2(r[2][1], r[2][2])
    psi = math.atan2(r[1][0], r[0][0]) % (2.0 * math.pi)
    return (phi, theta, psi)


def attitude_ned_to_enu(r_ned_frd: Mat3) -> Mat3:
    """R (FRD into NED) -> R (FLU into ENU).

    R_enu_flu = P R_ned_frd Q with P swapping N/E and negating D, Q negating Y and Z.
    """
    (a, b, c), (d, e, f), (g, h, i) = r_ned_frd
    # Rows of P R: (row NED-east, row NED-north, -row down); then columns * (1, -1, -1).
    return ((d, -e, -f), (a, -b, -c), (-g, h, i))


def attitude_enu_from_euler_ned(phi: float, theta: float, psi: float) -> Mat3:
    """R (FLU into ENU) from aerospace Euler angles (rad, NED/FRD): attitude_ned_to_enu of
    euler_ned_to_matrix in one call, to the bit (the same products; only signs move)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (
        (ct * sp, -(sf * st * sp + cf * cp), -(cf * st * sp - sf * cp)),
        (ct * cp, -(sf * st * cp - cf * sp), -(cf * st * cp + sf * sp)),
        (st, sf * ct, cf * ct),
    )


def attitude_enu_to_ned(r_enu_flu: Mat3) -> Mat3:
    """R (FLU into ENU) -> R (FRD into NED); the inverse of attitude_ned_to_enu."""
    (d, e, f), (a, b, c), (g, h, i) = r_enu_flu
    return ((a, -b, -c), (d, -e, -f), (-g, h, i))


def heading_ned_from_yaw_enu(yaw_enu: float) -> float:
    """Yaw about ENU up from east (rad, CCW) -> heading from north (rad, CW), in [0, 2 pi)."""
    return (math.pi / 2.0 - yaw_enu) % (2.0 * math.pi)


def yaw_enu_from_heading_deg(heading_deg: float) -> float:
    """A compass heading (deg clockwise from north: MAVLink's, a scenario's) -> yaw about up
    from east (rad, counter-clockwise), in (-pi, pi]."""
    return yaw_enu_from_heading_ned(math.radians(heading_deg))


def compass_unit(heading_deg: float) -> tuple[float, float]:
    """(east, north) unit vector of a compass heading (deg clockwise from north); exact on
    the four cardinal headings (sin(pi) is 1.2e-16, not 0)."""
    rad = math.radians(heading_deg)
    e, n = math.sin(rad), math.cos(rad)
    return (0.0 if abs(e) < 1e-12 else e, 0.0 if abs(n) < 1e-12 else n)


def yaw_enu_from_heading_ned(heading: float) -> float:
    """Heading from north (rad, CW) -> yaw about up from east (rad, CCW), in (-pi, pi]."""
    y = math.pi / 2.0 - heading
    return math.atan2(math.sin(y), math.cos(y))


# --- geodesy on the simulated spherical planet -------------------------------------


def _ecef(lat: float, lon: float, h: float, radius: float) -> Vec3:
    rr = radius + h
    return (rr * math.cos(lat) * math.cos(lon), rr * math.cos(lat) * math.sin(lon), rr * math.sin(lat))


class LocalTangentFrame:
    """The ENU tangent frame at a geodetic origin on a sphere of `radius_m`.

    Angles in rad, heights in m above the sphere. Exact (ECEF through), not flat-earth.
    """

    def __init__(self, lat0: float, lon0: float, radius_m: float, h0: float = 0.0):
        if not radius_m > 0.0:
            raise ValueError(f"planet radius must be positive, got {radius_m!r} m")
        self.lat0, self.lon0, self.radius = lat0, lon0, radius_m
        self._o = _ecef(lat0, lon0, h0, radius_m)
        sl, cl = math.sin(lat0), math.cos(lat0)
        so, co = math.sin(lon0), math.cos(lon0)
        # Rows: east, north, up, expressed in ECEF.
        self._e = (-so, co, 0.0)
        self._n = (-sl * co, -sl * so, cl)
        self._u = (cl * co, cl * so, sl)

    def to_enu(self, lat: float, lon: float, h: float) -> Vec3:
        # _ecef, inlined (the sim's every period), its products in the same order: the same bits
        rr = self.radius + h
        rc = rr * math.cos(lat)
        o = self._o
        dx, dy, dz = rc * math.cos(lon) - o[0], rc * math.sin(lon) - o[1], rr * math.sin(lat) - o[2]
        e, n, u = self._e, self._n, self._u
        # the east axis lies in the equatorial plane: e[2] is 0
        return (e[0] * dx + e[1] * dy, n[0] * dx + n[1] * dy + n[2] * dz, u[0] * dx + u[1] * dy + u[2] * dz)

    def enu_of_degrees(self, lat_deg: float, lon_deg: float, h_m: float) -> Vec3:
        """A position in degrees and metres above the sphere (MAVLink's, a scenario's) -> ENU m."""
        return self.to_enu(math.radians(lat_deg), math.radians(lon_deg), h_m)

    def degrees_of_enu(self, enu: Vec3) -> Vec3:
        """ENU (m) -> (lat deg, lon deg, h m): enu_of_degrees' inverse."""
        lat, lon, h = self.to_geodetic(enu)
        return (math.degrees(lat), math.degrees(lon), h)

    def to_geodetic(self, enu: Vec3) -> Vec3:
        """ENU (m) -> (lat rad, lon rad, h m)."""
        x = tuple(self._o[k] + enu[0] * self._e[k] + enu[1] * self._n[k] + enu[2] * self._u[k] for k in range(3))
        rr = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2)
        return (math.asin(x[2] / rr), math.atan2(x[1], x[0]), rr - self.radius)


def tilt_deg_from_up_z(up_z: float) -> float:
    """The tilt (deg) of a body whose Z axis has vertical component up_z (R[2][2], ENU)."""
    return math.degrees(math.acos(max(-1.0, min(1.0, up_z))))


def nees3(e: Vec3 | list[float], P: Mat3) -> float:
    """e^T P^-1 e for a 3-vector e and a symmetric positive 3x3 P (the closed-form inverse);
    inf when P is singular."""
    (a, b, c), (_, d, f), (_, _, i) = P
    A = d * i - f * f
    B = c * f - b * i
    C = b * f - c * d
    det = a * A + b * B + c * C
    if det <= 0:
        return math.inf
    D = a * i - c * c
    E = b * c - a * f
    F = a * d - b * b
    x, y, z = e
    return (A * x * x + D * y * y + F * z * z + 2 * (B * x * y + C * x * z + E * y * z)) / det
