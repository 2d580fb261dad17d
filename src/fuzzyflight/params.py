"""Declared parameters: one mechanism for plant parameters and controller gains.

A parameter is a dataclass field made with :func:`param`. Its metadata (unit,
description, admissible range, whether it is tunable and on which scale) is
declared once, next to the model or controller that uses it, and read by the
scenario validator, ``fuzzyflight show`` and the tuner.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

import jax
import jax.numpy as jnp
import numpy as np

from ._devices import to_device
from .errors import ConfigError

__all__ = ["ParamInfo", "param", "declared", "as_leaf", "resolve"]


@dataclasses.dataclass(frozen=True)
class ParamInfo:
    """Metadata of one declared parameter."""

    name: str
    default: Any
    unit: str
    doc: str
    bounds: tuple[float, float]
    tunable: bool
    scale: Literal["linear", "log"]
    tune_bounds: tuple[float, float] | None

    def check(self, value: Any, *, source: str | None = None, key: str | None = None) -> None:
        """Raise :class:`ConfigError` if ``value`` is NaN or outside ``bounds`` (±inf only where the bounds allow)."""
        try:  # numpy: each jnp call here was a small XLA compile at start-up
            arr = np.asarray(value)
        except (TypeError, ValueError):  # strings, ragged lists, tables
            raise ConfigError(f"expected a number for {self.name!r}, got {value!r}", source=source, key=key) from None
        if arr.dtype.kind not in "fiu" and arr.dtype != bool:
            raise ConfigError(f"expected a number for {self.name!r}, got {value!r}", source=source, key=key)
        lo, hi = self.bounds
        flat = [float(v) for v in arr.ravel()]
        for v in flat:
            if math.isnan(v):
                raise ConfigError(f"{self.name} must be a number, got NaN", source=source, key=key)
            if not (lo <= v <= hi):
                raise ConfigError(
                    f"{self.name} = {v} is outside its admissible range [{lo}, {hi}] {self.unit}",
                    source=source,
                    key=key,
                )


def param(
    default: Any,
    *,
    unit: str = "-",
    doc: str = "",
    bounds: tuple[float, float] = (-math.inf, math.inf),
    tunable: bool = False,
    scale: Literal["linear", "log"] = "linear",
    tune_bounds: tuple[float, float] | None = None,
) -> Any:
    """A numeric dataclass field (a pytree leaf) with declared metadata.

    Parameters
    ----------
    default
        Default value (scalar or array-like).
    unit
        SI unit as text.
    doc
        One-line description.
    bounds
        Admissible closed range; values outside are rejected with a clear error.
    tunable
        Whether the tuner may change it.
    scale
        ``"linear"`` or ``"log"``: the scale on which the tuner searches.
    tune_bounds
        Default search box for tuning (defaults to ``bounds`` when finite).
    """
    info = dict(unit=unit, doc=doc, bounds=bounds, tunable=tunable, scale=scale, tune_bounds=tune_bounds)
    if isinstance(default, (list, tuple)):
        return dataclasses.field(default_factory=lambda: tuple(default), metadata={"param": info})
    return dataclasses.field(default=default, metadata={"param": info})


def declared(cls: type) -> dict[str, ParamInfo]:
    """The declared parameters of a dataclass type, in field order."""
    out: dict[str, ParamInfo] = {}
    for f in dataclasses.fields(cls):
        meta = f.metadata.get("param")
        if meta is None:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        out[f.name] = ParamInfo(name=f.name, default=default, **meta)
    return out


def as_leaf(value: Any) -> jnp.ndarray:
    """Convert a configuration value to a float64 array leaf (through numpy, so that a Python or
    numpy value becomes a device array without an XLA compile; traced values stay traced)."""
    if isinstance(value, jax.Array):  # device arrays and tracers
        return value if value.dtype == jnp.float64 else jnp.asarray(value, dtype=jnp.float64)
    return to_device(value)


def resolve(
    cls: type,
    values: dict[str, Any],
    *,
    what: str,
    source: str | None = None,
    key_prefix: str = "",
) -> dict[str, jnp.ndarray]:
    """Check ``values`` against the parameters of ``cls`` and fill in defaults.

    Unknown names and out-of-range values raise :class:`ConfigError`
    naming the key and listing what is accepted.
    """
    info = declared(cls)
    for k in values:
        if k not in info:
            raise ConfigError(
                f"unknown parameter {k!r} for {what}; accepted: {', '.join(info) or '(none)'}",
                source=source,
                key=f"{key_prefix}{k}",
            )
    out = {}
    for name, p in info.items():
        v = values.get(name, p.default)
        p.check(v, source=source, key=f"{key_prefix}{name}")
        out[name] = as_leaf(v)
    return out
