"""Validated configuration tables: the schema of a waveform term, and pydantic validation errors
as the ``(dotted key, message)`` pairs of :class:`~fuzzyflight.core.errors.ConfigError`.

Scenario files, campaign specs and metric entries all report their problems through
:func:`format_validation_error`, so every message names the key and what was expected.
"""

from __future__ import annotations

import difflib
from typing import Any, Literal, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .signals import WAVEFORM_KINDS

__all__ = ["TermSpec", "problems", "format_validation_error"]


class TermSpec(BaseModel):
    """One waveform term (see :class:`fuzzyflight.core.signals.Waveform`); every number finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kind: str
    value: float | None = None
    amplitude: float | None = None
    slope: float | None = None
    t0: float | None = None
    t1: float | None = None
    frequency: float | None = Field(default=None, ge=0, description="[Hz]")
    phase: float | None = None

    @field_validator("kind")
    @classmethod
    def _kind(cls, v: str) -> str:
        if v not in WAVEFORM_KINDS:
            raise ValueError(f"unknown waveform kind {v!r}; expected one of {', '.join(WAVEFORM_KINDS)}")
        return v

    @model_validator(mode="after")
    def _gust_window(self) -> "TermSpec":
        if self.kind == "gust" and (self.t1 is None or not self.t1 > (self.t0 or 0.0)):
            raise ValueError(
                f"a gust needs its end t1 after its start t0 (t0 = {self.t0 or 0.0:g} s, t1 = {self.t1} s)"
            )
        return self

    def as_dict(self) -> dict[str, Any]:
        return {k: v for k, v in self.model_dump().items() if v is not None}


def _models(tp: Any) -> list[type[BaseModel]]:
    """The model classes an annotation may hold (``X``, ``X | None``, ``Annotated[A | B, ...]``)."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    if get_origin(tp) in (list, tuple, dict):
        return []
    return [m for arg in get_args(tp) for m in _models(arg)]


def _step(tp: Any, part: Any) -> Any:
    """The annotation found at ``part`` (a key or an index) inside annotation ``tp``."""
    if get_origin(tp) in (list, tuple) and isinstance(part, int):
        return get_args(tp)[0] if get_args(tp) else None
    if get_origin(tp) is dict:
        return get_args(tp)[1] if get_args(tp) else None
    for m in _models(tp):
        if part in m.model_fields:
            return m.model_fields[part].annotation
    for m in _models(tp):  # a tagged union puts the tag in the location
        if any(get_origin(f.annotation) is Literal and part in get_args(f.annotation) for f in m.model_fields.values()):
            return m
    if get_origin(tp) is not None and not _models(tp):
        for arg in get_args(tp):  # Optional[list[...]] and friends
            found = _step(arg, part)
            if found is not None:
                return found
    return None


def _accepted_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """The keys accepted by the table at ``loc`` (empty when unknown)."""
    tp: Any = model
    for part in loc:
        tp = _step(tp, part)
        if tp is None:
            return []
    ms = _models(tp)
    return list(ms[0].model_fields) if len(ms) == 1 else []


def problems(err: ValidationError, model: type[BaseModel] | None = None) -> list[tuple[str, str]]:
    """Every problem of a pydantic error as ``(dotted key, message)``, unknown keys first.

    An unknown key gets a did-you-mean among the keys accepted at its place (when ``model``,
    the validated class, is given).
    """
    out: list[tuple[int, str, str]] = []
    for e in err.errors():
        loc = tuple(e["loc"])
        key = ".".join(str(p) for p in loc)
        msg = e["msg"].removeprefix("Value error, ")
        rank = 1
        if e["type"] == "extra_forbidden":
            rank, msg = 0, "unknown key"
            known = _accepted_at(model, loc[:-1]) if model is not None else []
            if known:
                close = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.6)
                msg += f" (did you mean {close[0]!r}?)" if close else f"; accepted: {', '.join(known)}"
        elif e["type"] == "missing":
            msg = "required key is missing"
        elif "input" in e and e["type"] != "value_error":
            msg = f"{msg} (got {e['input']!r})"
        out.append((rank, key, msg))
    out.sort(key=lambda r: r[0])  # stable: unknown keys first, then file order
    return [(k, m) for _, k, m in out]


def format_validation_error(err: ValidationError, model: type[BaseModel] | None = None) -> tuple[str | None, str]:
    """A pydantic error as ``(key, message)`` for :class:`~fuzzyflight.core.errors.ConfigError`.

    One problem: its dotted key and message. Several: no single key, and a message listing
    every problem on its own line (unknown keys first, see :func:`problems`).
    """
    found = problems(err, model)
    if len(found) == 1:
        return found[0]
    lines = "".join(f"\n  {k}: {m}" if k else f"\n  {m}" for k, m in found)
    return None, f"{len(found)} problems:{lines}"
