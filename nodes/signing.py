"""MAVLink 2 message signing on the inter-vehicle and ground-station links.

Outgoing messages are signed by pymavlink. Incoming ones are verified here, not by
pymavlink: its check records a stream's timestamp before it checks the signature, so one
forged message with a far-future timestamp would make every real message after it look
like a replay and lock the real leader out. Here the signature is checked first; only a
message that carries the key moves the replay clock.

Key: a 32-byte file is the key itself; any other file holds a passphrase, and the key is
its SHA-256 (as MAVProxy's `signing setup PASSPHRASE` does).
"""

from __future__ import annotations

import hashlib
import struct
import time
from collections import Counter
from pathlib import Path

from bridge.mavlink_io import mavlink2

EPOCH_2015 = 1420070400  # MAVLink signing timestamps count 10 us units from 2015-01-01
NEW_STREAM_MAX_AGE = 60 * 100_000  # a new stream may start at most a minute behind (10 us units)
_TS = struct.Struct("<Q")


class SigningError(ValueError):
    """The signing key file cannot be used."""


def load_key(path: str | Path) -> bytes:
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise SigningError(f"--sign-key: cannot read {path}: {exc.strerror}") from None
    if len(raw) == 32:
        return raw
    text = raw.decode("utf-8", "replace").strip()
    if not text:
        raise SigningError(f"--sign-key: {path} is empty (give a 32-byte key or a passphrase)")
    return hashlib.sha256(text.encode()).digest()


def now_timestamp() -> int:
    return int((time.time() - EPOCH_2015) * 100_000)


def sign_outgoing(mav: mavlink2.MAVLink, key: bytes, link_id: int = 0) -> None:
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = now_timestamp()


class Verifier:
    """Accepts only messages signed with the key, each newer than the last of its stream."""

    def __init__(self, key: bytes):
        self.key = key
        self.last: dict[tuple[int, int, int], int] = {}
        self.newest = 0
        self.rejected: Counter = Counter()

    def check(self, msg) -> bool:
        buf = bytes(msg.get_msgbuf())
        if len(buf) < 13 + 12 or buf[0] != mavlink2.PROTOCOL_MARKER_V2 or not buf[2] & mavlink2.MAVLINK_IFLAG_SIGNED:
            self.rejected["unsigned"] += 1
            return False
        if hashlib.sha256(self.key + buf[:-6]).digest()[:6] != buf[-6:]:
            self.rejected["bad_signature"] += 1  # before any timestamp is believed
            return False
        ts = _TS.unpack(buf[-12:-6] + b"\0\0")[0]
        stream = (buf[-13], msg.get_srcSystem(), msg.get_srcComponent())
        last = self.last.get(stream)
        if last is not None and ts <= last:
            self.rejected["replay"] += 1
            return False
        if last is None and ts + NEW_STREAM_MAX_AGE < self.newest:
            self.rejected["stale_stream"] += 1
            return False
        self.last[stream] = ts
        self.newest = max(self.newest, ts)
        return True
