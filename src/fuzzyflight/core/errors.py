"""Exception types. The CLI prints any :class:`FuzzyflightError` in one or two
lines and exits with status 2; everything else is a bug."""

from __future__ import annotations

__all__ = ["FuzzyflightError", "ConfigError", "UnknownNameError"]


class FuzzyflightError(Exception):
    """Base class for errors caused by user input (files, names, parameters)."""


class ConfigError(FuzzyflightError, ValueError):
    """A configuration value (scenario, controller gain, FIS file, ...) is invalid.

    Parameters
    ----------
    message
        What is wrong and what was expected.
    source
        The file (or object) the value came from, if any.
    key
        The dotted key path of the offending value, if any.
    """

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None):
        self.source = source
        self.key = key
        self.detail = message
        where = ": ".join(p for p in (source, key) if p)
        super().__init__(f"{where}: {message}" if where else message)

    def located(self, source: str | None, key_prefix: str = "") -> "ConfigError":
        """The same error placed in ``source`` under ``key_prefix`` (if it had no source yet)."""
        if self.source is not None:
            return self
        key = f"{key_prefix}{self.key}" if self.key else (key_prefix.rstrip(".") or None)
        return ConfigError(self.detail, source=source, key=key)


class UnknownNameError(ConfigError, KeyError):
    """A plant, controller, scenario, reference or signal name is not registered.

    The message names the closest known name (a misspelling: ``did you mean 'smpc'?``, by
    :func:`difflib.get_close_matches`) and every known one.
    """

    def __init__(self, kind: str, name: str, known: list[str] | tuple[str, ...], **kw: str | None):
        import difflib

        self.kind, self.name, self.known = kind, name, tuple(known)
        close = difflib.get_close_matches(str(name), [str(k) for k in known], n=1, cutoff=0.6)
        hint = f"did you mean {close[0]!r}? " if close else ""
        super().__init__(f"unknown {kind} {name!r}; {hint}known: {', '.join(sorted(known)) or '(none)'}", **kw)

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return ConfigError.__str__(self)
