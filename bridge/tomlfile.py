"""TOML files read at the edge: a missing or malformed file is an error naming it."""

from __future__ import annotations

import tomllib
from pathlib import Path


def read(path: str | Path, what: str = "file", error: type[Exception] = ValueError) -> dict:
    """The TOML file at path as a dict; `error` (naming `what` and the path) when it is
    missing or not valid TOML."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise error(f"{what} {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
