"""Reference generators: smooth functions of time with automatic derivatives.

A reference defines its *base* signals ``p(t)`` (shape ``(n,)``); calling it
returns a dict with every base signal and its time derivatives up to
``order``, computed exactly by nested forward-mode differentiation
(``jax.jvp``) of ``p``. Names: ``"z"``, ``"dz"``, ``"d2z"``, ``"d3z"``, ...
"""

from __future__ import annotations

import abc
from typing import ClassVar

import jax
import jax.numpy as jnp

from .pytree import pytree_dataclass, static
from .signals import Signal, Waveform

__all__ = ["Reference", "Setpoint", "WaveformReference", "derivative_name"]


def derivative_name(name: str, k: int) -> str:
    """Name of the ``k``-th time derivative of signal ``name``."""
    return name if k == 0 else ("d" if k == 1 else f"d{k}") + name


class Reference(abc.ABC):
    """Base class of reference generators (pytree dataclasses).

    Subclasses define ``kind`` (registry name), :meth:`base_signals` and :meth:`base`,
    and carry a static field ``order`` (number of derivatives provided).
    """

    kind: ClassVar[str]
    description: ClassVar[str] = ""
    order: int

    @abc.abstractmethod
    def base_signals(self) -> tuple[Signal, ...]:
        """The base signals (before differentiation)."""

    @abc.abstractmethod
    def base(self, t: jnp.ndarray) -> jnp.ndarray:
        """Base signal values at time ``t`` [s], shape ``(n,)``."""

    def signals(self) -> tuple[Signal, ...]:
        """All signals returned by ``__call__``, with units, in output order."""
        out = []
        for s in self.base_signals():
            for k in range(self.order + 1):
                unit = s.unit if k == 0 else f"{s.unit}/s" if k == 1 else f"{s.unit}/s^{k}"
                out.append(Signal(derivative_name(s.name, k), unit, s.description))
        return tuple(out)

    def derivatives(self, t: jnp.ndarray) -> jnp.ndarray:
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

    def __call__(self, t: jnp.ndarray) -> dict[str, jnp.ndarray]:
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
    names: tuple[str, ...] = static(())
    units: tuple[str, ...] = static(())
    values: jnp.ndarray = None
    order: int = static(2)

    def base_signals(self) -> tuple[Signal, ...]:
        return tuple(Signal(n, u) for n, u in zip(self.names, self.units))

    def base(self, t: jnp.ndarray) -> jnp.ndarray:
        return self.values + 0.0 * t

    def derivatives(self, t: jnp.ndarray) -> jnp.ndarray:
        # constant: skip differentiation (fewer operations inside the simulation loop)
        return jnp.concatenate([self.values[None], jnp.zeros((self.order, self.values.shape[0]))])


@pytree_dataclass
class WaveformReference(Reference):
    """Each named signal is a :class:`~fuzzyflight.core.signals.Waveform` (sum of steps, ramps, sines)."""

    kind: ClassVar[str] = "waveform"
    description: ClassVar[str] = "per-signal sums of constant/step/pulse/ramp/sine terms"
    names: tuple[str, ...] = static(())
    units: tuple[str, ...] = static(())
    waves: tuple[Waveform, ...] = ()
    order: int = static(2)

    def base_signals(self) -> tuple[Signal, ...]:
        return tuple(Signal(n, u) for n, u in zip(self.names, self.units))

    def base(self, t: jnp.ndarray) -> jnp.ndarray:
        return jnp.stack([w(t) for w in self.waves])
