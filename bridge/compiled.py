"""The compiled twin of the datagrams' hot paths (bridge/_wire.c), if it is in use.

`wire` is the module when setup.py built it here, the host is one it serves (little-endian
IEEE floats) and $FORMATION_SIL_PURE_PYTHON is unset or empty; else None, and
bridge/xplane.py and bridge/mavlink_io.py run their Python paths alone (the same bytes,
more slowly). The same variable rules out the per-vehicle step's compiled arithmetic
(controllers/kernels.py asks `wanted()`). Setting it is how to compare the two, or to rule
the compiled code out when looking for a fault. After an edit of bridge/_wire.c, `pip install -e .` (or
`python setup.py build_ext --inplace`) builds it again: an editable install keeps the
module it built.
"""

from __future__ import annotations

import os
from types import ModuleType

VARIABLE = "FORMATION_SIL_PURE_PYTHON"


def wanted() -> bool:
    """False where $FORMATION_SIL_PURE_PYTHON rules the compiled code out: this module's
    `wire`, and controllers/kernels.py's functions."""
    return not os.environ.get(VARIABLE)


def _load() -> ModuleType | None:
    if not wanted():
        return None
    try:
        from bridge import _wire  # type: ignore[attr-defined]
    except ImportError:  # not built (no compiler where it was installed)
        return None
    return _wire if _wire.available else None


wire = _load()
