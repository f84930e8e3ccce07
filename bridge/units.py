"""Unit conversions: the one place that knows JSBSim's and X-Plane's units.

Everything inside the project is SI (m, kg, s, N, rad). Multiply a value in the named
unit by the constant to get SI; divide to go back.
"""

import math

M_PER_FT = 0.3048  # exact, by definition of the international foot
N_PER_LBF = 4.4482216152605  # exact: 0.45359237 kg * 9.80665 m/s^2
KG_PER_SLUG = N_PER_LBF / M_PER_FT  # 14.5939029372 kg
KGM2_PER_SLUGFT2 = KG_PER_SLUG * M_PER_FT**2  # 1.3558179483 kg m^2
NM_PER_LBFFT = N_PER_LBF * M_PER_FT  # 1.3558179483 N m
PA_PER_PSF = N_PER_LBF / M_PER_FT**2  # 47.880258889 Pa
MPS_PER_KT = 1852.0 / 3600.0  # exact, international knot
RAD_PER_DEG = math.pi / 180.0
DEG_PER_RAD = 180.0 / math.pi  # math.degrees' own factor: x * DEG_PER_RAD is math.degrees(x), bit for bit
M2_PER_FT2 = M_PER_FT**2


def ft_to_m(value_ft: float) -> float:
    """Feet to metres."""
    return value_ft * M_PER_FT


def m_to_ft(value_m: float) -> float:
    """Metres to feet."""
    return value_m / M_PER_FT


def lbf_to_n(value_lbf: float) -> float:
    """Pound-force to newtons."""
    return value_lbf * N_PER_LBF


def n_to_lbf(value_n: float) -> float:
    """Newtons to pound-force."""
    return value_n / N_PER_LBF


def deg_to_rad(value_deg: float) -> float:
    return value_deg * RAD_PER_DEG


def rad_to_deg(value_rad: float) -> float:
    return value_rad / RAD_PER_DEG


# Unit labels as JSBSim's XML writes them, with the factor to SI for each.
GAUSS_PER_T = 1e4  # exact: 1 gauss = 1e-4 T


def tesla_to_gauss(value_t: float) -> float:
    return value_t * GAUSS_PER_T


def isa_pressure_pa(height_m: float) -> float:
    """The ISA's static pressure (Pa) at a geopotential height (m) in the troposphere:
    101325 (1 - 2.25577e-5 h)^5.25588."""
    return 101325.0 * (1.0 - 2.25577e-5 * height_m) ** 5.25588


_XML_TO_SI = {
    "M": 1.0,
    "FT": M_PER_FT,
    "IN": M_PER_FT / 12.0,
    "KG": 1.0,
    "LBS": N_PER_LBF / 9.80665,  # pound-mass as JSBSim means it for weights
    "SLUG": KG_PER_SLUG,
    "KG*M2": 1.0,
    "SLUG*FT2": KGM2_PER_SLUGFT2,
    "M2": 1.0,
    "FT2": M2_PER_FT2,
    "N/M": 1.0,
    "LBS/FT": N_PER_LBF / M_PER_FT,
    "N/M/SEC": 1.0,
    "LBS/FT/SEC": N_PER_LBF / M_PER_FT,
    "M3/SEC2": 1.0,
    "FT3/SEC2": M_PER_FT**3,
    "RAD/SEC": 1.0,
}


def xml_to_si(value: float, unit: str) -> float:
    """A number from a JSBSim XML element with unit attribute `unit`, in SI."""
    try:
        return value * _XML_TO_SI[unit.strip().upper()]
    except KeyError:
        raise ValueError(f"unit {unit!r} is not one the project reads (known: {sorted(_XML_TO_SI)})") from None
