"""The controller contract.

A controller is an immutable pytree dataclass: gains are leaves declared with
:func:`fuzzyflight.core.params.param` (so a batch of controllers with different gains
can be ``vmap``-ed, and the tuner knows what it may change), structure is
static. It is built from the *nominal* plant model and never sees the true
plant parameters: events and model mismatch change the simulated plant only.

Contract (checked for every registered controller by ``tests/core/test_contracts.py``)::

    state = controller.init(y0, r0)
    state, u, telemetry = controller.step(state, t, y, r, key)

with ``y`` of shape ``(n_y,)`` (measured outputs of the plant, in the order of its
``output_signals``), ``r`` a dict of reference signals (see
:class:`fuzzyflight.core.reference.Reference`), ``u`` of shape ``(n_u,)`` and ``telemetry`` a
dict whose keys are exactly ``telemetry_signals`` and whose values are scalars.

A controller reads ``r`` by name and ``y`` by name too, through :class:`Outputs`::

    Y = Outputs.of(MyPlant)               # once: names -> static indices
    z = Y(y, "z")                         # inside step: y[2], nothing computed per step
    pos = Y.vector(y, "x", "y", "z")      # y[0:3]
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp

from . import params as _params
from .errors import ConfigError
from .plant import Plant
from .signals import Signal

__all__ = ["Controller", "Outputs", "Telemetry"]

Telemetry = dict[str, jnp.ndarray]


@dataclasses.dataclass(frozen=True)
class Outputs:
    """The measured outputs of one plant by name.

    The names resolve to Python integers when the controller is traced, so ``Y(y, "z")`` is
    ``y[2]`` and a run of consecutive outputs ``Y.vector(y, "x", "y", "z")`` is the slice
    ``y[0:3]`` (all of them: ``y`` itself): the same program as indexing by position, with the
    names checked. Hashable, so a controller may keep one as a static field.

    Parameters
    ----------
    names
        The plant's output names, in the order of ``y`` (:meth:`of` reads them).
    """

    names: tuple[str, ...]

    @classmethod
    def of(cls, plant: Plant | type[Plant]) -> "Outputs":
        """The outputs of a plant (class or instance): its ``output_signals``."""
        return cls(tuple(s.name for s in plant.output_signals))

    def index(self, name: str) -> int:
        """Position of output ``name`` in ``y``.

        Raises
        ------
        ConfigError
            When the plant measures no output of that name.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise ConfigError(f"no measured output {name!r}; the plant measures {', '.join(self.names)}") from None

    def __call__(self, y: jnp.ndarray, name: str) -> jnp.ndarray:
        """The measured output ``name`` (a scalar)."""
        return y[self.index(name)]

    def values(self, y: jnp.ndarray, *names: str) -> tuple[jnp.ndarray, ...]:
        """The measured outputs ``names``, one scalar each."""
        return tuple(y[self.index(n)] for n in names)

    def vector(self, y: jnp.ndarray, *names: str) -> jnp.ndarray:
        """The measured outputs ``names`` as one vector ``(len(names),)``."""
        idx = [self.index(n) for n in names]
        if idx == list(range(len(self.names))):
            return y
        if idx == list(range(idx[0], idx[0] + len(idx))):
            return y[idx[0] : idx[0] + len(idx)]
        return jnp.stack([y[i] for i in idx])


class Controller(abc.ABC):
    """Base class of all controllers.

    Subclasses are :func:`~fuzzyflight.core.pytree.pytree_dataclass` types that define

    * ``name`` (registry name), ``description``, ``plants`` (compatible plant names);
    * ``telemetry_signals``: named internal signals returned by :meth:`step`;
    * ``reference_signals``: names of the reference signals the controller reads;
    * ``stochastic``: ``True`` if :meth:`step` uses its PRNG key;
    * :meth:`create` (build from the nominal plant and validated gains),
      :meth:`init` and :meth:`step`.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    plants: ClassVar[tuple[str, ...]] = ()
    telemetry_signals: ClassVar[tuple[Signal, ...]] = ()
    reference_signals: ClassVar[tuple[str, ...]] = ()
    stochastic: ClassVar[bool] = False

    @classmethod
    @abc.abstractmethod
    def create(cls, plant: Plant, control_period: float, **gains: jnp.ndarray) -> "Controller":
        """Build from the nominal plant, the control period [s] and validated gains."""

    @abc.abstractmethod
    def init(self, y0: jnp.ndarray, r0: dict[str, jnp.ndarray]) -> Any:
        """Initial controller state (a pytree) from the first measurement and reference."""

    @abc.abstractmethod
    def step(
        self, state: Any, t: jnp.ndarray, y: jnp.ndarray, r: dict[str, jnp.ndarray], key: jax.Array
    ) -> tuple[Any, jnp.ndarray, Telemetry]:
        """One control update at time ``t`` [s]; the command is held for one control period."""

    # -- construction and metadata --------------------------------------------------
    @classmethod
    def parameters(cls) -> dict[str, _params.ParamInfo]:
        """Declared gains with units, ranges and tuning metadata."""
        return _params.declared(cls)

    @classmethod
    def build(
        cls,
        plant: Plant,
        *,
        control_period: float,
        source: str | None = None,
        key_prefix: str = "",
        **config: Any,
    ) -> "Controller":
        """Validate ``config`` (unknown names, ranges) and :meth:`create` the controller.

        Raises
        ------
        ConfigError
            For an incompatible plant, an unknown gain or an out-of-range value.
        """
        if cls.plants and plant.name not in cls.plants:
            raise ConfigError(
                f"controller {cls.name!r} works with plants {', '.join(cls.plants)}, not {plant.name!r}",
                source=source,
                key=key_prefix.rstrip(".") or None,
            )
        if not control_period > 0:
            raise ConfigError(f"control period must be > 0 s, got {control_period}", source=source)
        gains = _params.resolve(cls, config, what=f"controller {cls.name!r}", source=source, key_prefix=key_prefix)
        try:
            return cls.create(plant, float(control_period), **gains)
        except ConfigError as e:
            raise e.located(source, key_prefix) from None

    def with_gains(self, **gains: Any) -> "Controller":
        """A copy with some gains replaced (validated against the declared ranges)."""
        info = self.parameters()
        for k, v in gains.items():
            if k not in info:
                raise ConfigError(f"unknown gain {k!r} for controller {self.name!r}; accepted: {', '.join(info)}")
            info[k].check(v, key=k)
        return dataclasses.replace(self, **{k: _params.as_leaf(v) for k, v in gains.items()})  # type: ignore[type-var]
