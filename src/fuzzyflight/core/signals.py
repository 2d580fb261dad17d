"""Named signals with units, and waveforms of time used for references and disturbances."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from .pytree import pytree_dataclass, static

__all__ = ["Signal", "names", "index_of", "Waveform", "WAVEFORM_KINDS", "waveform"]


@dataclasses.dataclass(frozen=True)
class Signal:
    """Metadata of one scalar signal.

    Parameters
    ----------
    name
        Identifier used in files and APIs (``"z"``, ``"Omega1"``, ``"gamma"``).
    unit
        SI unit as text (``"m"``, ``"rad/s"``, ``"-"`` for dimensionless).
    description
        One line for tables and plot labels.
    """

    name: str
    unit: str = "-"
    description: str = ""

    def label(self) -> str:
        """Axis label ``"name [unit]"``."""
        return f"{self.name} [{self.unit}]"


def names(signals: tuple[Signal, ...]) -> tuple[str, ...]:
    """The names of a tuple of signals."""
    return tuple(s.name for s in signals)


def index_of(signals: tuple[Signal, ...], name: str) -> int:
    """Position of ``name`` in ``signals`` (static; raise ``KeyError`` if absent)."""
    for i, s in enumerate(signals):
        if s.name == name:
            return i
    raise KeyError(name)


@pytree_dataclass
class Waveform:
    """A scalar function of time, the sum of elementary terms.

    Each term ``k`` has a kind (static) and numeric parameters (leaves):

    ============ ======================================================== ==============
    kind         value at time t                                          parameters
    ============ ======================================================== ==============
    ``constant`` a                                                        a
    ``step``     a · [t ≥ t0]                                             a, t0
    ``pulse``    a · [t0 ≤ t < t1]                                        a, t0, t1
    ``ramp``     a · max(t − t0, 0)                                       a (slope), t0
    ``sine``     a · sin(2π f (t − t0) + φ) · [t ≥ t0]                    a, f [Hz], φ [rad], t0
    ``gust``     a/2 · (1 − cos(2π (t − t0)/(t1 − t0))) · [t0 ≤ t ≤ t1]   a (peak), t0, t1
    ============ ======================================================== ==============

    ``gust`` is the "1 − cosine" discrete gust of MIL-F-8785C §3.7.4 (there in velocity; here in
    the unit of the channel it acts on), rising from 0 at t0 to its peak a at (t0 + t1)/2 and back.
    """

    kinds: tuple[str, ...] = static()
    a: jnp.ndarray = None  # type: ignore[assignment]  # set by the builder; (K,) amplitude / value / slope
    t0: jnp.ndarray = None  # type: ignore[assignment]  # set by the builder; (K,) start time [s]
    t1: jnp.ndarray = None  # type: ignore[assignment]  # set by the builder; (K,) end time [s] (pulse)
    f: jnp.ndarray = None  # type: ignore[assignment]  # set by the builder; (K,) frequency [Hz] (sine)
    phi: jnp.ndarray = None  # type: ignore[assignment]  # set by the builder; (K,) phase [rad] (sine)

    def __call__(self, t: jnp.ndarray | float, t_hold: jnp.ndarray | float | None = None) -> jnp.ndarray:
        """Value at ``t``. Discontinuous terms (step, pulse) are evaluated at ``t_hold`` when given:
        the simulator passes the start of the integration step, so a jump on the step grid
        acts from that step on and never leaks into the previous step's Runge–Kutta stages."""
        t_jump = t if t_hold is None else t_hold
        total = jnp.zeros_like(jnp.asarray(t, dtype=jnp.float64))
        for k, kind in enumerate(self.kinds):
            a, t0 = self.a[k], self.t0[k]
            if kind == "constant":
                v = a * jnp.ones_like(total)
            elif kind == "step":
                v = jnp.where(t_jump >= t0, a, 0.0)
            elif kind == "pulse":
                v = jnp.where((t_jump >= t0) & (t_jump < self.t1[k]), a, 0.0)
            elif kind == "ramp":
                v = a * jnp.maximum(t - t0, 0.0)
            elif kind == "sine":
                v = jnp.where(t >= t0, a * jnp.sin(2 * jnp.pi * self.f[k] * (t - t0) + self.phi[k]), 0.0)
            elif kind == "gust":  # continuous: evaluated at t; an empty window (t1 <= t0) is 0
                width = self.t1[k] - t0
                on = (t >= t0) & (t <= self.t1[k])
                tau = jnp.where(on, (t - t0) / jnp.where(width > 0, width, 1.0), 0.0)
                v = jnp.where(on, 0.5 * a * (1.0 - jnp.cos(2 * jnp.pi * tau)), 0.0)
            else:  # validated when built
                raise ValueError(kind)
            total = total + v
        return total


WAVEFORM_KINDS = ("constant", "step", "pulse", "ramp", "sine", "gust")


def waveform(terms: list[dict]) -> Waveform:
    """Build a :class:`Waveform` from term dictionaries (already validated).

    Each dictionary has ``kind`` and any of ``a``/``value``/``amplitude``/``slope``,
    ``t0``, ``t1``, ``frequency``, ``phase``.
    """

    def get(term: dict, *keys: str, default: float = 0.0) -> float:
        for k in keys:
            if k in term:
                return float(term[k])
        return default

    kinds = tuple(t["kind"] for t in terms)
    col = lambda *keys, default=0.0: jnp.array([get(t, *keys, default=default) for t in terms], dtype=jnp.float64)  # noqa: E731
    return Waveform(
        kinds=kinds,
        a=col("value", "amplitude", "slope", "a"),
        t0=col("t0"),
        t1=col("t1", default=jnp.inf),
        f=col("frequency"),
        phi=col("phase"),
    )
