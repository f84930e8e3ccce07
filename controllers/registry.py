"""Where position laws are found: one registry, the single list every choice is made from.

A law is named in one of three ways (`--law X`, `law = "X"` or `[law] name = "X"`):
- a registered name: the project's `paper`, `tracking` and `integral`, and any law an
  installed package declares in the entry-point group `formation_sil.laws`
  (`[project.entry-points."formation_sil.laws"] consensus = "mylab.laws:Consensus"`);
- `package.module:Class`, imported from the Python path (PYTHONPATH, or an installed
  package): no registration needed.
`register_law(name, cls)` adds one for this process only (notebooks, tests); a fleet's
nodes are other processes, so a law they fly must be importable by one of the ways above.
"""

from __future__ import annotations

import importlib
from typing import Mapping

from controllers.law import Airframe, LawParamError, PositionLaw
from controllers.position import IntegralLaw, PaperLaw, TrackingLaw

ENTRY_POINT_GROUP = "formation_sil.laws"
DEFAULT_LAW = "tracking"
_BUILTIN: dict[str, type] = {"paper": PaperLaw, "tracking": TrackingLaw, "integral": IntegralLaw}
PROJECT_LAWS = tuple(_BUILTIN)  # the project's own laws, in the order of the paper's study
_registered: dict[str, type] = {}


class LawError(ValueError):
    """A law cannot be found, is not a law, or refuses its parameters; the message says which."""


def register_law(name: str, cls: type) -> None:
    """Make `cls` known as `name` in this process."""
    if not name or ":" in name:
        raise ValueError(f"a law's name is a non-empty word without ':', got {name!r}")
    _check_class(cls, name)
    _registered[name] = cls


def _entry_points() -> dict:
    """The installed packages' laws, name -> EntryPoint (imported here, not at start-up:
    importlib.metadata is heavy, and every node imports this module)."""
    import importlib.metadata

    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def names() -> tuple[str, ...]:
    """Every registered law's name: the project's first, then this process's, then installed packages'."""
    out = list(_BUILTIN) + [n for n in _registered if n not in _BUILTIN]
    return tuple(out + sorted(n for n in _entry_points() if n not in out))


def builtin_index(name: str) -> int:
    """A law's index among the project's own laws (the FORM_LAW parameter), -1 for any other."""
    return list(_BUILTIN).index(name) if name in _BUILTIN else -1


def _check_class(cls, what: str) -> type:
    if not isinstance(cls, type):
        raise LawError(f"{what} is not a law: it is a {type(cls).__name__}, not a class")
    if not callable(getattr(cls, "update", None)):
        raise LawError(f"{what} is not a law: {cls.__name__} has no update(inp) method")
    return cls


def resolve(spec: str) -> type:
    """The class a law's name or `module:Class` stands for; LawError says what is wrong."""
    if not isinstance(spec, str) or not spec.strip():
        raise LawError(f"a law is a name or module:Class, got {spec!r}")
    if spec in _BUILTIN:
        return _BUILTIN[spec]
    if spec in _registered:
        return _registered[spec]
    if ":" not in spec:
        eps = _entry_points()
        if spec in eps:
            try:
                return _check_class(eps[spec].load(), f"{spec!r} (entry point {eps[spec].value})")
            except LawError:
                raise
            except Exception as exc:
                raise LawError(f"the entry point {spec!r} ({eps[spec].value}) does not load: "
                               f"{type(exc).__name__}: {exc}") from None
        raise LawError(f"no law {spec!r}: the laws are {', '.join(names())}, or give module:Class")
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise LawError(f"a law given as module:Class needs both parts, got {spec!r}")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            raise LawError(f"no module {module_name!r} for the law {spec!r} (is it on PYTHONPATH?)") from None
        raise LawError(f"the module {module_name!r} of the law {spec!r} does not import: {exc}") from None
    except Exception as exc:
        raise LawError(f"the module {module_name!r} of the law {spec!r} does not import: "
                       f"{type(exc).__name__}: {exc}") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise LawError(f"no class {attr!r} in the module {module_name!r} (law {spec!r})")
        obj = getattr(obj, part)
    return _check_class(obj, spec)


def build(spec: str, params: Mapping | None, airframe: Airframe) -> PositionLaw:
    """A law instance for one vehicle; a bad parameter is a LawError naming it."""
    cls = resolve(spec)
    try:
        return cls(dict(params or {}), airframe)
    except LawParamError as exc:
        raise LawError(f"[law] {exc}") from None
    except LawError:
        raise
    except Exception as exc:
        raise LawError(f"the law {spec!r} refused its parameters: {type(exc).__name__}: {exc}") from None
