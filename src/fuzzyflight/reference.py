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

from ._pytree import pytree_dataclass, static
from .params import param
from .signals import Signal, Waveform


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
        """Array ``(order + 1, n)``: the base signals and their derivatives at ``t``."""
        t = jnp.asarray(t, dtype=jnp.float64)
        fns = [self.base]
        for _ in range(self.order):
            prev = fns[-1]
            fns.append(lambda s, prev=prev: jax.jvp(prev, (s,), (jnp.ones_like(s),))[1])
        return jnp.stack([f(t) for f in fns])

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
    """Each named signal is a :class:`~fuzzyflight.signals.Waveform` (sum of steps, ramps, sines)."""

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


@pytree_dataclass
class Helix(Reference):
    """Helical path ``x = R cos ωt``, ``y = R sin ωt``, ``z = z0 + v_z t``, ``ψ = ψ0``.

    With zero initial conditions the vehicle starts off the path at ``(0, 0, 0)``,
    so the start is step-like and yields a settling time and an overshoot
    (reference sheet ``quadrotor.md`` §2.7).
    """

    kind: ClassVar[str] = "helix"
    description: ClassVar[str] = "helical path (x, y, z, psi)"
    radius: jnp.ndarray = param(1.0, unit="m", doc="helix radius R", bounds=(0.0, 1e3))
    omega: jnp.ndarray = param(0.3, unit="rad/s", doc="angular rate ω", bounds=(-1e2, 1e2))
    z0: jnp.ndarray = param(1.0, unit="m", doc="initial altitude", bounds=(-1e4, 1e4))
    climb_rate: jnp.ndarray = param(0.05, unit="m/s", doc="vertical speed v_z", bounds=(-1e2, 1e2))
    psi0: jnp.ndarray = param(0.0, unit="rad", doc="constant yaw", bounds=(-10.0, 10.0))
    order: int = static(4)

    def base_signals(self) -> tuple[Signal, ...]:
        return (Signal("x", "m"), Signal("y", "m"), Signal("z", "m"), Signal("psi", "rad"))

    def base(self, t: jnp.ndarray) -> jnp.ndarray:
        wt = self.omega * t
        return jnp.stack(
            [
                self.radius * jnp.cos(wt),
                self.radius * jnp.sin(wt),
                self.z0 + self.climb_rate * t,
                self.psi0 + 0.0 * t,
            ]
        )
