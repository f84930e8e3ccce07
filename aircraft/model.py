"""The Python view of a vehicle, read from its JSBSim XML: the single source of truth.

Nothing here is typed by hand: mass, inertia, rotor geometry, kf, ktau, motor lag and
drag area come from `<folder>/<name>/<name>.xml`, the planet from
`aircraft/paper_world.xml`, the control specification from `<folder>/<name>/control.toml`.
All values SI; rotor positions in the paper's body frame (FLU: forward, left, up).

Airframes are found on a search path, as JSBSim's aircraft path: the folders of the
environment variable FORMATION_SIL_AIRCRAFT_PATH (separated by os.pathsep, ':' on Linux)
first, in order, then the shipped aircraft/. The first folder holding `<name>/<name>.xml`
and `<name>/control.toml` wins. The launcher's `--aircraft-path` puts its folders in
front, in the environment, so that every process it starts finds the same airframes.
"""

from __future__ import annotations

import functools
import math
import os
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from bridge.units import xml_to_si

AIRCRAFT_ROOT = Path(__file__).resolve().parent  # the shipped airframes
PATH_VARIABLE = "FORMATION_SIL_AIRCRAFT_PATH"
DEFAULT_VEHICLE = "gyro200_x8"
WORLD_FILE = AIRCRAFT_ROOT / "paper_world.xml"


class ModelError(ValueError):
    """The vehicle's XML or spec is missing something the project needs, or is inconsistent."""


@dataclass(frozen=True)
class Rotor:
    name: str
    position_m: tuple[float, float, float]  # FLU, from the CG
    spin: int  # +1: reaction torque about body +Z (up) is +ktau*T; -1: the opposite


@dataclass(frozen=True)
class World:
    radius_m: float
    gm_m3_s2: float

    @property
    def g0_m_s2(self) -> float:
        """Gravity at the ground (sphere surface), m/s^2."""
        return self.gm_m3_s2 / self.radius_m**2


@dataclass(frozen=True)
class VehicleModel:
    name: str
    xml_path: Path
    mass_kg: float
    inertia_kgm2: tuple[float, float, float]  # I1, I2, I3 about body X, Y, Z
    rotors: tuple[Rotor, ...]
    kf_n: float  # thrust per unit throttle, N (Eq. 13)
    ktau_nm: float  # reaction torque per unit throttle, N m (Eq. 14)
    motor_tau_s: float  # first-order motor lag time constant, s
    drag_area_m2: float  # CdA of the isotropic body drag, m^2
    arm_length_m: float  # the largest distance of a rotor from the CG in the body's XY plane
    world: World
    spec: dict
    prop_radius_m: float  # a propeller's radius (the XML's rotor/prop-radius-m)

    @property
    def size_m(self) -> float:
        """The radius of the disc the vehicle fills seen from above (m): its longest arm plus a
        propeller's radius. Two vehicles whose centres come closer than the sum of their
        sizes touch."""
        return self.arm_length_m + self.prop_radius_m

    @property
    def hover_throttle(self) -> float:
        """Per-rotor throttle that holds the vehicle in the world's gravity: m g / (n kf)."""
        return self.mass_kg * self.world.g0_m_s2 / (len(self.rotors) * self.kf_n)


def _num(el: ET.Element | None, what: str) -> float:
    if el is None or el.text is None:
        raise ModelError(f"missing {what}")
    try:
        value = float(el.text)
    except ValueError:
        raise ModelError(f"{what} is not a number: {el.text!r}") from None
    unit = el.get("unit")
    return xml_to_si(value, unit) if unit else value


def _location(el: ET.Element | None, what: str) -> tuple[float, float, float]:
    if el is None:
        raise ModelError(f"missing {what}")
    unit = el.get("unit", "IN")
    xyz = []
    for axis in "xyz":
        child = el.find(axis)
        if child is None or child.text is None:
            raise ModelError(f"{what} has no <{axis}>")
        xyz.append(xml_to_si(float(child.text), unit))
    return (xyz[0], xyz[1], xyz[2])


def _declared_properties(root: ET.Element) -> dict[str, float]:
    props = {}
    for el in root.iter("property"):
        value = el.get("value")
        if value is not None and el.text:
            props[el.text.strip()] = float(value)
    return props


def load_world(path: Path = WORLD_FILE) -> World:
    root = ET.parse(path).getroot()
    a = _num(root.find("semimajor_axis"), f"{path}: semimajor_axis")
    b = _num(root.find("semiminor_axis"), f"{path}: semiminor_axis")
    if a != b:
        raise ModelError(f"{path}: the project's world is a sphere, got a={a} m, b={b} m")
    if _num(root.find("rotation_rate"), f"{path}: rotation_rate") != 0.0:
        raise ModelError(f"{path}: the project's world does not rotate")
    return World(radius_m=a, gm_m3_s2=_num(root.find("GM"), f"{path}: GM"))


def search_path() -> tuple[Path, ...]:
    """The folders airframes are looked for in, in order: FORMATION_SIL_AIRCRAFT_PATH's, then aircraft/."""
    extra = [Path(p).expanduser() for p in os.environ.get(PATH_VARIABLE, "").split(os.pathsep) if p.strip()]
    return (*extra, AIRCRAFT_ROOT)


def use_path(folders) -> None:
    """Put folders (paths, or one os.pathsep-separated string) in front of the search path,
    for this process and every process it starts (through the environment). A folder that
    does not exist is a ModelError naming it."""
    if isinstance(folders, (str, Path)):
        folders = [p for p in str(folders).split(os.pathsep) if p.strip()]
    new = []
    for f in folders:
        p = Path(f).expanduser().resolve()
        if not p.is_dir():
            raise ModelError(f"aircraft path {str(f)!r} is not a folder")
        new.append(str(p))
    old = [p for p in os.environ.get(PATH_VARIABLE, "").split(os.pathsep) if p.strip()]
    os.environ[PATH_VARIABLE] = os.pathsep.join(new + [p for p in old if p not in new])


def _is_airframe(folder: Path) -> bool:
    return (folder / f"{folder.name}.xml").is_file() and (folder / "control.toml").is_file()


def airframes() -> tuple[str, ...]:
    """The airframes there are: every <name>/ holding <name>.xml and control.toml in a folder of the search path."""
    names: set[str] = set()
    for root in search_path():
        if root.is_dir():
            names.update(p.name for p in root.iterdir() if _is_airframe(p))
    return tuple(sorted(names))


def find(name: str) -> Path:
    """The folder of airframe `name`: the first on the search path; ModelError if none has it."""
    if isinstance(name, str) and name and "/" not in name and name not in (".", ".."):
        for root in search_path():
            if _is_airframe(root / name):
                return root / name
    where = ", ".join(str(p) for p in search_path())
    raise ModelError(f"no airframe {name!r} (the airframes are {', '.join(airframes())}; looked in {where})")


def load(name: str = DEFAULT_VEHICLE) -> VehicleModel:
    """Read <name>/<name>.xml and control.toml, found on the search path, into a
    VehicleModel (SI, FLU).

    The files are read once per process and folder; the model is immutable (its spec is
    not to be changed: copy it with dataclasses.replace)."""
    return _load(find(name))


@functools.lru_cache(maxsize=None)
def _load(folder: Path) -> VehicleModel:
    name = folder.name
    xml_path = folder / f"{name}.xml"
    root = ET.parse(xml_path).getroot()
    mb = root.find("mass_balance")
    if mb is None:
        raise ModelError(f"{xml_path}: no <mass_balance>")
    mass = _num(mb.find("emptywt"), "mass_balance/emptywt")
    inertia = tuple(_num(mb.find(k), f"mass_balance/{k}") for k in ("ixx", "iyy", "izz"))
    props = _declared_properties(root)
    for key in ("rotor/kf-N", "rotor/ktau-Nm", "rotor/prop-radius-m"):
        if key not in props:
            raise ModelError(f"{xml_path}: property {key} is not declared")

    ext = root.find("external_reactions")
    if ext is None:
        raise ModelError(f"{xml_path}: no <external_reactions> (the rotors' forces and moments)")
    forces = {f.get("name"): f for f in ext.findall("force")}
    moments = {m.get("name"): m for m in ext.findall("moment")}
    rotors = []
    for n in range(1, len(forces) + 1):
        force = forces.get(f"rotor{n}")
        moment = moments.get(f"rotor{n}-reaction")
        if force is None or moment is None:
            raise ModelError(f"{xml_path}: rotor{n} needs a force and a rotor{n}-reaction moment")
        xs, ys, zs = _location(force.find("location"), f"rotor{n} location")
        # Structural frame is X aft, Y right, Z up; FLU is X forward, Y left, Z up.
        pos = (-xs + 0.0, -ys + 0.0, zs)
        mz_body_down = _num(moment.find("direction/z"), f"rotor{n}-reaction direction z")
        rotors.append(Rotor(f"rotor{n}", pos, spin=1 if mz_body_down < 0 else -1))
    if len(rotors) < 4:
        raise ModelError(f"{xml_path}: a multirotor needs at least 4 rotors, found {len(rotors)}")
    arm = max(math.hypot(r.position_m[0], r.position_m[1]) for r in rotors)

    lags = {el.get("name"): el for el in root.iter("lag_filter")}
    c1s = {_num(el.find("c1"), f"lag_filter {name} c1") for name, el in lags.items()}
    if len(lags) != len(rotors) or len(c1s) != 1:
        raise ModelError(f"{xml_path}: need one lag_filter per rotor, all with the same c1")
    cd_el = root.find("aerodynamics/axis/function/product/value")
    drag_area = _num(root.find("metrics/wingarea"), "metrics/wingarea") * _num(cd_el, "drag coefficient")

    spec_path = folder / "control.toml"
    with open(spec_path, "rb") as fh:
        spec = tomllib.load(fh)
    return VehicleModel(
        name=name,
        xml_path=xml_path,
        mass_kg=mass,
        inertia_kgm2=inertia,  # type: ignore[arg-type]  # three values, as a tuple comprehension builds them
        rotors=tuple(rotors),
        kf_n=props["rotor/kf-N"],
        ktau_nm=props["rotor/ktau-Nm"],
        motor_tau_s=1.0 / c1s.pop(),
        drag_area_m2=drag_area,
        arm_length_m=arm,
        world=load_world(),
        spec=spec,
        prop_radius_m=props["rotor/prop-radius-m"],
    )


def most_rotors(names) -> int:
    """The largest rotor count among these airframes (the width of a fleet's throttle columns)."""
    return max(len(load(n).rotors) for n in names)
