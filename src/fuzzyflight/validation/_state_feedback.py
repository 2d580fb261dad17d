"""Generic linear state feedback ``u = u0 − K (y − y_ref)``."""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from ..core.controller import Controller
from ..core.errors import ConfigError
from ..core.params import param
from ..core.pytree import pytree_dataclass, static


@pytree_dataclass
class StateFeedback(Controller):
    """Linear state feedback on the measured output.

    ``u = u0 − K (y − y_ref)`` where ``y_ref[j]`` is the reference signal with the
    same name as output ``j`` (zero when the reference has none). ``K`` has shape
    ``(n_u, n_y)``; ``u0`` shape ``(n_u,)``. Works with any plant.
    """

    name: ClassVar[str] = "state-feedback"
    description: ClassVar[str] = "u = u0 - K (y - y_ref), any plant"
    K: jnp.ndarray = param(0.0, unit="mixed", doc="feedback gain matrix (n_u × n_y), scalar broadcast", any_shape=True)
    u0: jnp.ndarray = param(0.0, unit="mixed", doc="feed-forward input (n_u,), scalar broadcast", any_shape=True)
    ref_names: tuple[str | None, ...] = static(())

    @classmethod
    def create(cls, plant, control_period, *, K, u0):
        n_u, n_y = len(plant.input_signals), len(plant.output_signals)
        K = jnp.broadcast_to(K, (n_u, n_y)) if K.ndim < 2 else K
        if K.shape != (n_u, n_y):
            raise ConfigError(f"K must have shape ({n_u}, {n_y}) for plant {plant.name!r}, got {K.shape}", key="K")
        u0 = jnp.broadcast_to(u0, (n_u,))
        return cls(K=jnp.asarray(K), u0=jnp.asarray(u0), ref_names=tuple(s.name for s in plant.output_signals))

    def init(self, y0, r0):
        return ()

    def step(self, state, t, y, r, key):
        y_ref = jnp.stack([r.get(n, jnp.zeros(())) for n in self.ref_names])
        return state, self.u0 - self.K @ (y - y_ref), {}
