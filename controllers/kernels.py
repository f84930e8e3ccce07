"""The per-vehicle step's compiled arithmetic (controllers/_kernels.c), if it is in use.

`cascade` (the built-in laws' position law, attitude loop and allocation: cascade.py) and
`rotor_residual` (the rotor watch's lag and residual: rotor_watch.py) are the compiled
module's functions when setup.py built it here and $FORMATION_SIL_PURE_PYTHON
(bridge/compiled.py) does not rule it out; else None, and those modules run their Python
alone (the same bits, more slowly). Each returns None where the Python path must run.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any, Callable

from bridge import compiled
from controllers.law import ZERO


def _load() -> ModuleType | None:
    if not compiled.wanted():
        return None
    try:
        from controllers import _kernels  # type: ignore[attr-defined]
    except ImportError:  # not built (no compiler where it was installed)
        return None
    _kernels.setup(ZERO, math.hypot)
    module: ModuleType = _kernels
    return module


_module = _load()
cascade: Callable[..., Any] | None = None if _module is None else _module.cascade
rotor_residual: Callable[..., Any] | None = None if _module is None else _module.rotor_residual
