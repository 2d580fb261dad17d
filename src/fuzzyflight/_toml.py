"""Reading TOML input files with errors that name the file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .errors import ConfigError


def parse(text: str, source: str) -> dict[str, Any]:
    """Parse TOML text; a syntax error becomes a :class:`ConfigError` naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"not valid TOML: {e}", source=source) from None


def read(path: str | Path, what: str) -> dict[str, Any]:
    """Read and parse a TOML file (``what``, e.g. ``"gains file"``, names it in errors)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} not found", source=str(path))
    return parse(path.read_text(), str(path))
