"""A link's per-frame stamps in a node's report, written compactly.

Every node stamps the frames it sends and receives on each of its links, {frame: Unix time
in whole us} (the launcher's `max_latency_ms` and `loss_by_s` of metrics.json come from
them). A 20 s flight has 1,800 frames a link; as JSON objects, each entry costs the node a
conversion of its key and its value to text, and the launcher the parse of both back, more
than the rest of the report. So a report carries them as two base64 strings of
little-endian int64 arrays, the frames and the stamps, in the mapping's order:

    {"frames": "AAAAAAAAAAABAAAAAAAAAA==", "us": "..."}

`unpack` reads that, and the plain object of earlier run folders ({"12": 1797929455503244}).
"""

from __future__ import annotations

import base64
import struct
from collections.abc import Mapping


def _b64(values, n: int) -> str:
    # struct converts each int straight to int64; array("q", ...) parses a format per item,
    # twice the instructions
    return base64.b64encode(struct.pack(f"<{n}q", *values)).decode("ascii")


def _ints(text: str) -> tuple[int, ...]:
    raw = base64.b64decode(text)
    if len(raw) % 8:
        raise ValueError(f"stamps of {len(raw)} bytes, not whole int64s")
    return struct.unpack(f"<{len(raw) // 8}q", raw)


def pack(stamps: Mapping[int, int]) -> dict[str, str]:
    """{frame: us} as the report writes it."""
    n = len(stamps)
    return {"frames": _b64(stamps.keys(), n), "us": _b64(stamps.values(), n)}


def unpack(packed) -> dict[int, int]:
    """What pack() wrote, or a plain {frame: us} object (its keys as text), as {frame: us};
    ValueError when it is neither."""
    if isinstance(packed, dict) and set(packed) == {"frames", "us"} and isinstance(packed["frames"], str):
        frames, us = _ints(packed["frames"]), _ints(packed["us"])
        if len(frames) != len(us):
            raise ValueError(f"stamps of {len(frames)} frames but {len(us)} times")
        return dict(zip(frames, us, strict=True))
    if isinstance(packed, dict):
        return {int(k): int(v) for k, v in packed.items()}
    raise ValueError(f"stamps must be an object, got {type(packed).__name__}")
