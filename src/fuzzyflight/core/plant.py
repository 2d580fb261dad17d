"""The plant contract.

A plant is an immutable pytree dataclass whose fields are its physical
parameters (declared with :func:`fuzzyflight.core.params.param`, with units and
ranges). Signals are class-level metadata. Scenario events replace parameter
fields at run time (e.g. a payload changes ``m``), so the dynamics must read
parameters from ``self`` only.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import jax.numpy as jnp

from . import params as _params
from .signals import Signal, index_of

__all__ = ["Plant"]


class Plant(abc.ABC):
    """Base class of all plants.

    Subclasses are decorated with :func:`fuzzyflight.core.pytree.pytree_dataclass`
    and define

    * ``name``: registry name;
    * ``state_signals``, ``input_signals``, ``output_signals``: tuples of
      :class:`~fuzzyflight.core.signals.Signal` (shapes ``(n_x,)``, ``(n_u,)``, ``(n_y,)``);
    * ``disturbance_signals``: channels ``d`` entering :meth:`dynamics` (may be empty);
    * ``presets``: named parameter sets, ``{"preset": {"param": value}}``;
    * :meth:`dynamics` and optionally :meth:`saturate`, :meth:`output`,
      :meth:`initial_state`.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    state_signals: ClassVar[tuple[Signal, ...]]
    input_signals: ClassVar[tuple[Signal, ...]]
    output_signals: ClassVar[tuple[Signal, ...]]
    disturbance_signals: ClassVar[tuple[Signal, ...]] = ()
    presets: ClassVar[dict[str, dict[str, float]]] = {}
    default_preset: ClassVar[str | None] = None

    # -- dynamics -----------------------------------------------------------------
    @abc.abstractmethod
    def dynamics(self, t: jnp.ndarray, x: jnp.ndarray, u: jnp.ndarray, d: jnp.ndarray) -> jnp.ndarray:
        """State derivative ``dx/dt`` (shape ``(n_x,)``) for applied input ``u`` and disturbance ``d``."""

    def saturate(self, u: jnp.ndarray) -> jnp.ndarray:
        """Actuator limits: the input actually applied for command ``u`` (default: none)."""
        return u

    def output(self, x: jnp.ndarray) -> jnp.ndarray:
        """Noise-free measurement ``y = h(x)`` (default: the full state)."""
        return x

    def initial_state(self) -> jnp.ndarray:
        """Nominal initial state (default: zeros)."""
        return jnp.zeros(len(self.state_signals))

    # -- construction and metadata -------------------------------------------------
    @classmethod
    def parameters(cls) -> dict[str, _params.ParamInfo]:
        """Declared physical parameters with units and ranges."""
        return _params.declared(cls)

    @classmethod
    def from_config(
        cls, preset: str | None = None, *, source: str | None = None, key_prefix: str = "", **values: Any
    ) -> "Plant":
        """Build a plant from an optional preset plus parameter overrides, validated."""
        from .errors import ConfigError

        preset = preset if preset is not None else cls.default_preset
        base: dict[str, Any] = {}
        if preset is not None:
            if preset not in cls.presets:
                raise ConfigError(
                    f"unknown preset {preset!r} for plant {cls.name!r}; known: {', '.join(cls.presets)}",
                    source=source,
                    key=f"{key_prefix}preset",
                )
            base.update(cls.presets[preset])
        base.update(values)
        return cls(**_params.resolve(cls, base, what=f"plant {cls.name!r}", source=source, key_prefix=key_prefix))

    @classmethod
    def state_index(cls, name: str) -> int:
        return index_of(cls.state_signals, name)

    @classmethod
    def input_index(cls, name: str) -> int:
        return index_of(cls.input_signals, name)

    @classmethod
    def output_index(cls, name: str) -> int:
        return index_of(cls.output_signals, name)
