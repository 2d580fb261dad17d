"""Reading TOML input files with errors that name the file (and preparing data for writing TOML)."""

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


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of an input file; a missing, unreadable or binary file is a :class:`ConfigError`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} not found" + (" (it is a folder)" if path.is_dir() else ""), source=str(path))
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{what} is not UTF-8 text (byte {e.start}: {e.reason}); is it a binary file?", source=str(path)
        ) from None
    except OSError as e:
        raise ConfigError(f"cannot read {what}: {e.strerror}", source=str(path)) from None


def read(path: str | Path, what: str) -> dict[str, Any]:
    """Read and parse a TOML file (``what``, e.g. ``"gains file"``, names it in errors)."""
    return parse(read_text(path, what), str(path))


def drop_none(d: Any) -> Any:
    """``d`` without ``None`` values at any depth (TOML has no null)."""
    if isinstance(d, dict):
        return {k: drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [drop_none(v) for v in d]
    return d
