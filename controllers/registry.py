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

from typing import Any, Mapping

from controllers.law import Airframe, LawParamError, PositionLaw
from controllers.plugins import PluginError, Registry
from controllers.position import IntegralLaw, PaperLaw, TrackingLaw

ENTRY_POINT_GROUP = "formation_sil.laws"
DEFAULT_LAW = "tracking"


class LawError(PluginError):
    """A law cannot be found, is not a law, or refuses its parameters; the message says which."""


LAWS = Registry(
    "law",
    ENTRY_POINT_GROUP,
    {"paper": PaperLaw, "tracking": TrackingLaw, "integral": IntegralLaw},
    LawError,
    "update(inp)",
)
PROJECT_LAWS = tuple(LAWS.builtin)  # the project's own laws, in the order of the paper's study
register_law = LAWS.register
names = LAWS.names
resolve = LAWS.resolve


def builtin_index(name: str) -> int:
    """A law's index among the project's own laws (the FORM_LAW parameter), -1 for any other."""
    return PROJECT_LAWS.index(name) if name in PROJECT_LAWS else -1


def build(spec: str, params: Mapping[str, Any] | None, airframe: Airframe) -> PositionLaw:
    """A law instance for one vehicle; a bad parameter is a LawError naming it."""
    cls = resolve(spec)
    try:
        law: PositionLaw = cls(dict(params or {}), airframe)
        return law
    except LawParamError as exc:
        raise LawError(f"[law] {exc}") from None
    except LawError:
        raise
    except Exception as exc:
        raise LawError(f"the law {spec!r} refused its parameters: {type(exc).__name__}: {exc}") from None
