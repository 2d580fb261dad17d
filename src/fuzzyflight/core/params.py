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

from ..runtime.devices import to_device
from .errors import ConfigError

__all__ = ["ParamInfo", "param", "declared", "as_leaf", "resolve", "check_order"]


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
    #: ``"real"``, ``"integer"`` (a whole number) or ``"flag"`` (0 or 1)
    kind: Literal["real", "integer", "flag"] = "real"
    #: the name of a parameter of the same class this one may not exceed (elementwise): a lower
    #: limit names its upper limit (``Phi_min`` → ``"Phi_max"``)
    at_most: str | None = None
    #: whether a value of any shape is accepted (a scalar default broadcast); otherwise a scalar
    #: default takes only scalars
    any_shape: bool = False

    def check(self, value: Any, *, source: str | None = None, key: str | None = None) -> None:
        """Raise :class:`ConfigError` unless ``value`` is a number (or an array of the default's
        shape) of this parameter's kind, not NaN, inside ``bounds`` (±inf only where they allow)."""
        what = "a number" if np.ndim(self.default) == 0 else f"an array of shape {np.shape(self.default)}"
        try:  # numpy: a jnp call here would be a small XLA compile at start-up
            arr = np.asarray(value)
        except (TypeError, ValueError):  # strings, ragged lists, tables
            raise ConfigError(f"expected {what} for {self.name!r}, got {value!r}", source=source, key=key) from None
        if arr.dtype.kind not in "fiu" and arr.dtype != bool:
            raise ConfigError(f"expected {what} for {self.name!r}, got {value!r}", source=source, key=key)
        if np.ndim(self.default) == 0 and arr.ndim != 0 and not self.any_shape:
            raise ConfigError(f"expected a number for {self.name!r}, got {value!r}", source=source, key=key)
        lo, hi = self.bounds
        for v in (float(v) for v in arr.ravel()):
            if math.isnan(v):
                raise ConfigError(f"{self.name} must be a number, got NaN", source=source, key=key)
            if not (lo <= v <= hi):
                raise ConfigError(
                    f"{self.name} = {v} is outside its admissible range [{lo}, {hi}] {self.unit}",
                    source=source,
                    key=key,
                )
            if self.kind == "integer" and v != math.floor(v):
                raise ConfigError(f"{self.name} must be a whole number, got {v:g}", source=source, key=key)
            if self.kind == "flag" and v not in (0.0, 1.0):
                raise ConfigError(f"{self.name} is a switch: 0 (off) or 1 (on), got {v:g}", source=source, key=key)


def param(
    default: Any,
    *,
    unit: str = "-",
    doc: str = "",
    bounds: tuple[float, float] = (-math.inf, math.inf),
    tunable: bool = False,
    scale: Literal["linear", "log"] = "linear",
    tune_bounds: tuple[float, float] | None = None,
    kind: Literal["real", "integer", "flag"] = "real",
    at_most: str | None = None,
    any_shape: bool = False,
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
    kind
        ``"real"``; ``"integer"``: whole numbers only; ``"flag"``: 0 (off) or 1 (on).
    at_most
        Name of a parameter of the same class that this one may not exceed (a lower limit names
        its upper limit); :func:`resolve` checks the pair after filling in defaults.
    any_shape
        Accept arrays of any shape for a scalar default (broadcast by the model); without it a
        scalar default takes only a number.
    """
    if kind == "flag":
        bounds = (0.0, 1.0)
    info = dict(
        unit=unit,
        doc=doc,
        bounds=bounds,
        tunable=tunable,
        scale=scale,
        tune_bounds=tune_bounds,
        kind=kind,
        at_most=at_most,
        any_shape=any_shape,
    )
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
    check_order(
        info, {n: values.get(n, p.default) for n, p in info.items()}, source=source, key_prefix=key_prefix, given=values
    )
    return out


def check_order(
    info: dict[str, ParamInfo],
    values: dict[str, Any],
    *,
    source: str | None = None,
    key_prefix: str = "",
    given: dict[str, Any] | None = None,
    when: str = "",
) -> None:
    """Raise :class:`ConfigError` where a parameter exceeds the one it is declared ``at_most``
    (``values``: every parameter's value; the error names the key of the pair that was given,
    ``when`` says at what time, for values set by an event)."""
    for name, p in info.items():
        if p.at_most is None:
            continue
        lo, hi = np.asarray(values[name], dtype=float), np.asarray(values[p.at_most], dtype=float)
        if np.any(lo > hi):
            k = name if given is None or name in given or p.at_most not in given else p.at_most
            raise ConfigError(
                f"{name} = {_show(lo)} exceeds {p.at_most} = {_show(hi)}{when}: a lower limit must "
                f"not be above its upper limit",
                source=source,
                key=f"{key_prefix}{k}",
            )


def _show(v: np.ndarray) -> str:
    return f"{float(v):g}" if v.ndim == 0 else "[" + ", ".join(f"{x:g}" for x in v.ravel()) + "]"
