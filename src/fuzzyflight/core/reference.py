"""Reference generators: smooth functions of time with automatic derivatives.

A reference defines its *base* signals ``p(t)`` (shape ``(n,)``); calling it
returns a dict with every base signal and its time derivatives up to
``order``, computed exactly by nested forward-mode differentiation
(``jax.jvp``) of ``p``. Names: ``"z"``, ``"dz"``, ``"d2z"``, ``"d3z"``, ...
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
from pydantic import ValidationError

from .config import TermSpec, format_validation_error
from .errors import ConfigError
from .params import resolve
from .pytree import pytree_dataclass, static
from .signals import Signal, Waveform, waveform

__all__ = ["Reference", "Setpoint", "WaveformReference", "derivative_name"]


def derivative_name(name: str, k: int) -> str:
    """Name of the ``k``-th time derivative of signal ``name``."""
    return name if k == 0 else ("d" if k == 1 else f"d{k}") + name


def _order(config: dict, source: str | None, key_prefix: str) -> dict[str, int]:
    """``{"order": n}`` from the table (removed from it), ``{}`` when it gives none."""
    order = config.pop("order", None)
    if order is None:
        return {}
    if not (isinstance(order, int) and 0 <= order <= 6):
        raise ConfigError("order must be an integer in 0..6", source=source, key=f"{key_prefix}order")
    return {"order": order}


def _named_table(config: dict, field: str, source: str | None, key_prefix: str, *, number: bool) -> tuple:
    """The table ``field`` of named signals and the units of its names, checked; no other key left."""
    table = config.pop(field, {})
    units = config.pop("units", {})
    if config:
        raise ConfigError("unknown key", source=source, key=f"{key_prefix}{next(iter(config))}")
    if not isinstance(table, dict):
        raise ConfigError(f"expected a table, got {table!r}", source=source, key=f"{key_prefix}{field}")
    if not isinstance(units, dict) or not all(isinstance(u, str) for u in units.values()):
        raise ConfigError("expected a table of unit strings", source=source, key=f"{key_prefix}units")
    if number:
        for k, v in table.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"expected a finite number, got {v!r}", source=source, key=f"{key_prefix}{field}.{k}")
    return table, tuple(units.get(k, "-") for k in table)


class Reference(abc.ABC):
    """Base class of reference generators (pytree dataclasses).

    Subclasses define ``kind`` (registry name), :meth:`base_signals` and :meth:`base`,
    and carry a static field ``order`` (number of derivatives provided). A scenario's
    ``[reference]`` table builds one through :meth:`from_config`.
    """

    kind: ClassVar[str]
    description: ClassVar[str] = ""
    order: int

    @classmethod
    def from_config(
        cls, config: Mapping[str, Any], *, source: str | None = None, key_prefix: str = "reference."
    ) -> "Reference":
        """The reference of a configuration table (a scenario's ``[reference]`` without ``kind``).

        The default reads ``order`` and the parameters the class declares
        (:func:`~fuzzyflight.core.params.param` fields, checked and defaulted by
        :func:`~fuzzyflight.core.params.resolve`); a reference with other fields overrides it.

        Raises
        ------
        ConfigError
            Naming the key (``key_prefix`` + its name) of an unknown or invalid entry.
        """
        config = dict(config)
        order = _order(config, source, key_prefix)
        kw = resolve(cls, config, what=f"reference {cls.kind!r}", source=source, key_prefix=key_prefix)
        return cls(**kw, **order)

    @abc.abstractmethod
    def base_signals(self) -> tuple[Signal, ...]:
        """The base signals (before differentiation)."""

    @abc.abstractmethod
    def base(self, t: jnp.ndarray | float) -> jnp.ndarray:
        """Base signal values at time ``t`` [s], shape ``(n,)``."""

    def signals(self) -> tuple[Signal, ...]:
        """All signals returned by ``__call__``, with units, in output order."""
        out = []
        for s in self.base_signals():
            for k in range(self.order + 1):
                unit = s.unit if k == 0 else f"{s.unit}/s" if k == 1 else f"{s.unit}/s^{k}"
                out.append(Signal(derivative_name(s.name, k), unit, s.description))
        return tuple(out)

    def derivatives(self, t: jnp.ndarray | float) -> jnp.ndarray:
        """Array ``(order + 1, n)``: the base signals and their derivatives at ``t``.

        One nested ``jvp`` gives every order at once: the primals of the ``k``-th level are
        orders ``0 … k−1`` and its last tangent is order ``k``. (Differentiating each order on
        its own traced the base 1 + 2 + 4 + … times instead of 2^order.)"""
        t = jnp.asarray(t, dtype=jnp.float64)

        def upto(k):
            """s ↦ [p(s), p'(s), …, p⁽ᵏ⁾(s)]."""
            if k == 0:
                return lambda s: [self.base(s)]
            lower = upto(k - 1)

            def fn(s):
                primals, tangents = jax.jvp(lower, (s,), (jnp.ones_like(s),))
                return primals + [tangents[-1]]

            return fn

        return jnp.stack(upto(self.order)(t))

    def __call__(self, t: jnp.ndarray | float) -> dict[str, jnp.ndarray]:
        d = self.derivatives(t)
        return {
            derivative_name(s.name, k): d[k, i]
            for i, s in enumerate(self.base_signals())
            for k in range(self.order + 1)
        }


@pytree_dataclass
class Setpoint(Reference):
    """Constant values for named signals (all derivatives zero)."""

    kind: ClassVar[str] = "setpoint"
    description: ClassVar[str] = "constant set-points; values = {signal = value}"
    names: tuple[str, ...] = static(default=())
    units: tuple[str, ...] = static(default=())
    values: jnp.ndarray = None  # type: ignore[assignment]  # set by the builder
    order: int = static(default=2)

    @classmethod
    def from_config(
        cls, config: Mapping[str, Any], *, source: str | None = None, key_prefix: str = "reference."
    ) -> "Setpoint":
        """From ``values = {signal = number}``, ``units = {signal = "unit"}`` and ``order``."""
        config = dict(config)
        order = _order(config, source, key_prefix)
        values, units = _named_table(config, "values", source, key_prefix, number=True)
        return cls(names=tuple(values), units=units, values=jnp.asarray([float(v) for v in values.values()]), **order)

    def base_signals(self) -> tuple[Signal, ...]:
        return tuple(Signal(n, u) for n, u in zip(self.names, self.units))

    def base(self, t: jnp.ndarray | float) -> jnp.ndarray:
        return self.values + 0.0 * t

    def derivatives(self, t: jnp.ndarray | float) -> jnp.ndarray:
        # constant: skip differentiation (fewer operations inside the simulation loop)
        return jnp.concatenate([self.values[None], jnp.zeros((self.order, self.values.shape[0]))])


@pytree_dataclass
class WaveformReference(Reference):
    """Each named signal is a :class:`~fuzzyflight.core.signals.Waveform` (sum of steps, ramps, sines)."""

    kind: ClassVar[str] = "waveform"
    description: ClassVar[str] = "per-signal sums of constant/step/pulse/ramp/sine/gust terms"
    names: tuple[str, ...] = static(default=())
    units: tuple[str, ...] = static(default=())
    waves: tuple[Waveform, ...] = ()
    order: int = static(default=2)

    @classmethod
    def from_config(
        cls, config: Mapping[str, Any], *, source: str | None = None, key_prefix: str = "reference."
    ) -> "WaveformReference":
        """From ``signals = {signal = [term, ...]}`` (terms: :class:`~fuzzyflight.core.config.TermSpec`
        tables), ``units = {signal = "unit"}`` and ``order``."""
        config = dict(config)
        order = _order(config, source, key_prefix)
        sigs, units = _named_table(config, "signals", source, key_prefix, number=False)
        for n, terms in sigs.items():
            if not (isinstance(terms, list) and all(isinstance(t, dict) for t in terms)):
                raise ConfigError(
                    "expected a list of waveform terms ({kind = ..., ...} tables)",
                    source=source,
                    key=f"{key_prefix}signals.{n}",
                )
        waves = []
        for n, terms in sigs.items():
            try:
                waves.append(waveform([TermSpec.model_validate(t).as_dict() for t in terms]))
            except ValidationError as e:
                key, msg = format_validation_error(e, TermSpec)
                raise ConfigError(
                    msg, source=source, key=f"{key_prefix}signals.{n}" + (f".{key}" if key else "")
                ) from None
        return cls(names=tuple(sigs), units=units, waves=tuple(waves), **order)

    def base_signals(self) -> tuple[Signal, ...]:
        return tuple(Signal(n, u) for n, u in zip(self.names, self.units))

    def base(self, t: jnp.ndarray | float) -> jnp.ndarray:
        return jnp.stack([w(t) for w in self.waves])
